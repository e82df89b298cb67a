/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR). Portable C99. */
#ifndef TILT_CRC16_H
#define TILT_CRC16_H
#include <stddef.h>
#include <stdint.h>

#define CRC16_INIT 0xFFFFu

/* Fold one byte into a running CRC (start from CRC16_INIT). */
uint16_t crc16_update(uint16_t crc, uint8_t byte);
/* CRC of a whole buffer; the check value of "123456789" is 0x29B1. */
uint16_t crc16_ccitt(const uint8_t *data, size_t len);

#endif
