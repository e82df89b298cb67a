/* CRC-16/CCITT-FALSE, a byte at a time by 8-bit shifts and XORs (no table: 512 bytes would cost an
 * ATmega328P a quarter of its RAM); identical to the bitwise MSB-first definition. */
#include "crc16.h"

static inline uint16_t step(uint16_t crc, uint8_t byte)
{
    /* x = top byte ^ input, folded; then crc' = (crc << 8) ^ (x << 12) ^ (x << 5) ^ x, written
     * byte by byte so that avr-gcc -Os needs no 16-bit shift loops (about 15 cycles a byte
     * instead of about 100). */
    uint8_t x = (uint8_t)((uint8_t)(crc >> 8) ^ byte);
    uint8_t hi, lo;
    x ^= (uint8_t)(x >> 4);
    hi = (uint8_t)((uint8_t)crc ^ (uint8_t)(x << 4) ^ (uint8_t)(x >> 3));
    lo = (uint8_t)((uint8_t)(x << 5) ^ x);
    return (uint16_t)(((uint16_t)hi << 8) | lo);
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
