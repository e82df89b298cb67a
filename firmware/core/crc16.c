/* CRC-16/CCITT-FALSE, a byte at a time by shifts and XORs (no table: 512 bytes would cost an
 * ATmega328P a quarter of its RAM); identical to the bitwise MSB-first definition. */
#include "crc16.h"

static inline uint16_t step(uint16_t crc, uint8_t byte)
{
    crc = (uint16_t)((crc >> 8) | (crc << 8));
    crc ^= byte;
    crc ^= (uint16_t)((crc & 0xFFu) >> 4);
    crc ^= (uint16_t)(crc << 12);
    crc ^= (uint16_t)((crc & 0xFFu) << 5);
    return crc;
}

uint16_t crc16_update(uint16_t crc, uint8_t byte)
{
    return step(crc, byte);
}

uint16_t crc16_ccitt(const uint8_t *data, size_t len)
{
    uint16_t crc = CRC16_INIT;
    size_t i;
    for (i = 0; i < len; i++)
        crc = step(crc, data[i]);
    return crc;
}
