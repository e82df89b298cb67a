#include "frame.h"

#include "cobs.h"
#include "crc16.h"

void frame_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

void frame_put_u32(uint8_t *p, uint32_t v)
{
    frame_put_u16(p, (uint16_t)(v & 0xFFFFu));
    frame_put_u16(p + 2, (uint16_t)(v >> 16));
}

size_t frame_encode(uint8_t type, const uint8_t *payload, size_t payload_len, uint8_t *out)
{
    uint8_t body[FRAME_MAX_BODY];
    size_t i, body_len, wire_len;
    uint16_t crc;
    if (payload_len > FRAME_MAX_PAYLOAD)
        return 0;
    body[0] = PROTO_VERSION;
    body[1] = type;
    for (i = 0; i < payload_len; i++)
        body[2 + i] = payload[i];
    body_len = payload_len + 2u;
    crc = crc16_ccitt(body, body_len);
    frame_put_u16(body + body_len, crc);
    body_len += 2u;
    wire_len = cobs_encode(body, body_len, out);
    out[wire_len++] = 0x00;
    return wire_len;
}

size_t frame_encode_hello(const frame_hello *h, uint8_t *out)
{
    uint8_t p[HELLO_FIXED_LEN + HELLO_NAME_MAX];
    uint8_t n = 0;
    p[0] = h->fw_major;
    p[1] = h->fw_minor;
    p[2] = h->fw_patch;
    p[3] = h->who_am_i;
    frame_put_u16(p + 4, h->rate_hz);
    frame_put_u32(p + 6, h->baud);
    if (h->name)
        while (n < HELLO_NAME_MAX && h->name[n] != '\0') {
            p[HELLO_FIXED_LEN + n] = (uint8_t)h->name[n];
            n++;
        }
    p[10] = n;
    return frame_encode(FRAME_HELLO, p, HELLO_FIXED_LEN + n, out);
}

static void put_i16x3(uint8_t *p, const int16_t v[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++)
        frame_put_u16(p + 2 * i, (uint16_t)v[i]);
}

size_t frame_encode_sample(const frame_sample *s, uint8_t *out)
{
    uint8_t p[SAMPLE_PAYLOAD_LEN];
    frame_put_u16(p, s->seq);
    frame_put_u32(p + 2, s->t_us);
    put_i16x3(p + 6, s->gravity_q14);
    put_i16x3(p + 12, s->accel);
    put_i16x3(p + 18, s->gyro);
    p[24] = s->flags;
    return frame_encode(FRAME_SAMPLE, p, sizeof p, out);
}

size_t frame_encode_status(const frame_status *s, uint8_t *out)
{
    uint8_t p[STATUS_PAYLOAD_LEN];
    frame_put_u32(p, s->t_us);
    frame_put_u16(p + 4, s->i2c_errors);
    frame_put_u16(p + 6, s->sensor_resets);
    frame_put_u16(p + 8, s->tx_dropped);
    frame_put_u16(p + 10, s->rx_bad);
    p[12] = s->flags;
    return frame_encode(FRAME_STATUS, p, sizeof p, out);
}

size_t frame_encode_ack(uint8_t command, uint8_t tag, uint8_t result, uint8_t *out)
{
    uint8_t p[ACK_PAYLOAD_LEN];
    p[0] = command;
    p[1] = tag;
    p[2] = result;
    return frame_encode(FRAME_ACK, p, sizeof p, out);
}

size_t frame_encode_command(uint8_t command, uint8_t tag, uint16_t arg, uint8_t *out)
{
    uint8_t p[4];
    p[0] = command;
    p[1] = tag;
    frame_put_u16(p + 2, arg);
    return frame_encode(FRAME_COMMAND, p, sizeof p, out);
}
