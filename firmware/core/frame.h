/* Frame encoder of docs/protocol.md (wire = COBS(version type payload crc16le) 0x00). Portable C99. */
#ifndef TILT_FRAME_H
#define TILT_FRAME_H
#include <stddef.h>
#include <stdint.h>

#define PROTO_VERSION 1u

#define FRAME_HELLO   0x01u
#define FRAME_SAMPLE  0x02u
#define FRAME_STATUS  0x03u
#define FRAME_ACK     0x04u
#define FRAME_COMMAND 0x10u

#define FRAME_MAX_PAYLOAD 60u                 /* largest body is 64 bytes */
#define FRAME_MAX_BODY    (FRAME_MAX_PAYLOAD + 4u)
#define FRAME_MAX_WIRE    (FRAME_MAX_BODY + 2u) /* COBS overhead 1 byte + delimiter */

#define SAMPLE_PAYLOAD_LEN 25u
#define STATUS_PAYLOAD_LEN 13u
#define ACK_PAYLOAD_LEN     3u
#define HELLO_FIXED_LEN    11u
#define HELLO_NAME_MAX     24u

/* SAMPLE flag bits */
#define SAMPLE_ACCEL_REJECTED     0x01u
#define SAMPLE_GYRO_BIAS_LEARNING 0x02u
#define SAMPLE_STILL              0x04u
#define SAMPLE_ACCEL_CALIBRATED   0x08u
#define SAMPLE_GYRO_SATURATED     0x10u
#define SAMPLE_ACCEL_SATURATED    0x20u
#define SAMPLE_TX_OVERFLOW        0x40u
#define SAMPLE_RECOVERING         0x80u

/* STATUS flag bits */
#define STATUS_SENSOR_LOST     0x01u
#define STATUS_STREAMING       0x02u
#define STATUS_WATCHDOG_RESET  0x04u
#define STATUS_ACCEL_CAL_VALID 0x08u

typedef struct frame_hello {
    uint8_t fw_major, fw_minor, fw_patch, who_am_i;
    uint16_t rate_hz;
    uint32_t baud;
    const char *name; /* ASCII, NUL-terminated; cut at HELLO_NAME_MAX */
} frame_hello;

typedef struct frame_sample {
    uint16_t seq;
    uint32_t t_us;
    int16_t gravity_q14[3];
    int16_t accel[3];
    int16_t gyro[3];
    uint8_t flags;
} frame_sample;

typedef struct frame_status {
    uint32_t t_us;
    uint16_t i2c_errors, sensor_resets, tx_dropped, rx_bad;
    uint8_t flags;
} frame_status;

/* Each writes one whole wire frame (delimiter included) into out, which needs FRAME_MAX_WIRE
 * bytes, and returns its length in bytes; 0 if the payload is too long. */
size_t frame_encode(uint8_t type, const uint8_t *payload, size_t payload_len, uint8_t *out);
size_t frame_encode_hello(const frame_hello *h, uint8_t *out);
size_t frame_encode_sample(const frame_sample *s, uint8_t *out);
size_t frame_encode_status(const frame_status *s, uint8_t *out);
size_t frame_encode_ack(uint8_t command, uint8_t tag, uint8_t result, uint8_t *out);
size_t frame_encode_command(uint8_t command, uint8_t tag, uint16_t arg, uint8_t *out);

/* Little-endian field writers, shared with the command parser. */
void frame_put_u16(uint8_t *p, uint16_t v);
void frame_put_u32(uint8_t *p, uint32_t v);

#endif
