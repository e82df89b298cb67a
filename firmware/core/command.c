#include "command.h"

#include "cobs.h"
#include "crc16.h"

void cmd_parser_init(cmd_parser *p)
{
    p->len = 0;
    p->overrun = 0;
}

uint16_t cmd_parser_size(void)
{
    return (uint16_t)sizeof(cmd_parser);
}

uint8_t cmd_is_known(uint8_t id)
{
    return (uint8_t)(id >= CMD_REQUEST_HELLO && id <= CMD_ACCEL_CAL_CLEAR);
}

static uint8_t parse_frame(const uint8_t *wire, uint8_t n, cmd_command *out)
{
    uint8_t body[CMD_BUFFER_LEN];
    long len = cobs_decode(wire, n, body);
    uint16_t crc;
    if (len < 4)
        return CMD_FEED_CRC_ERROR;
    crc = (uint16_t)(body[len - 2] | ((uint16_t)body[len - 1] << 8));
    if (crc16_ccitt(body, (size_t)(len - 2)) != crc)
        return CMD_FEED_CRC_ERROR;
    if (body[0] != PROTO_VERSION)
        return CMD_FEED_VERSION;
    if (body[1] != FRAME_COMMAND || len != 2 + 4 + 2)
        return CMD_FEED_MALFORMED;
    out->id = body[2];
    out->tag = body[3];
    out->arg = (uint16_t)(body[4] | ((uint16_t)body[5] << 8));
    return CMD_FEED_COMMAND;
}

uint8_t cmd_parser_feed(cmd_parser *p, uint8_t byte, cmd_command *out)
{
    if (byte == 0x00) {
        uint8_t n = p->len, was_overrun = p->overrun;
        p->len = 0;
        p->overrun = 0;
        if (was_overrun)
            return CMD_FEED_OVERRUN;
        if (n == 0)
            return CMD_FEED_NONE; /* idle line or back-to-back delimiters */
        return parse_frame(p->buf, n, out);
    }
    if (p->overrun)
        return CMD_FEED_NONE;
    if (p->len >= CMD_BUFFER_LEN) {
        p->overrun = 1;
        p->len = 0;
        return CMD_FEED_NONE;
    }
    p->buf[p->len++] = byte;
    return CMD_FEED_NONE;
}
