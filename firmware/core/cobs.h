/* Consistent Overhead Byte Stuffing (Cheshire and Baker, 1999). Portable C99. */
#ifndef TILT_COBS_H
#define TILT_COBS_H
#include <stddef.h>
#include <stdint.h>

/* Worst-case encoded size of n input bytes (without the 0x00 delimiter). */
#define COBS_MAX_ENCODED(n) ((n) + (n) / 254u + 1u)

/* Encode n bytes into out (room for COBS_MAX_ENCODED(n)); returns the encoded length.
 * The output holds no 0x00; the caller appends the delimiter. */
size_t cobs_encode(const uint8_t *in, size_t n, uint8_t *out);

/* Decode n encoded bytes (delimiter excluded) into out (room for n bytes); returns the decoded
 * length, or -1 when the input holds a 0x00 or a code byte points past its end. */
long cobs_decode(const uint8_t *in, size_t n, uint8_t *out);

#endif
