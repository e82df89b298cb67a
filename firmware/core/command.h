/* Host-command parser: its own frame decoder (COBS, CRC, version, type, length) for the
 * COMMAND frames of docs/protocol.md, fed one byte at a time. Portable C99. */
#ifndef TILT_COMMAND_H
#define TILT_COMMAND_H
#include <stdint.h>

#include "frame.h"

#define CMD_REQUEST_HELLO  0x01u
#define CMD_SET_RATE       0x02u
#define CMD_LEVEL          0x03u
#define CMD_CALIBRATE_GYRO 0x04u
#define CMD_START          0x05u
#define CMD_STOP           0x06u
#define CMD_ACCEL_CAL_POSE 0x07u
#define CMD_ACCEL_CAL_SAVE 0x08u
#define CMD_ACCEL_CAL_CLEAR 0x09u

#define ACK_OK              0u
#define ACK_BAD_ARGUMENT    1u
#define ACK_BUSY            2u
#define ACK_UNKNOWN_COMMAND 3u
#define ACK_SENSOR_LOST     4u
#define ACK_NOT_STILL       5u

/* What cmd_parser_feed saw with this byte. */
#define CMD_FEED_NONE      0u /* nothing complete yet (or an empty frame between delimiters) */
#define CMD_FEED_COMMAND   1u /* *out holds a command */
#define CMD_FEED_CRC_ERROR 2u /* bad COBS or CRC */
#define CMD_FEED_MALFORMED 3u /* good CRC, but not a COMMAND of 4 payload bytes */
#define CMD_FEED_VERSION   4u /* good CRC, another protocol version */
#define CMD_FEED_OVERRUN   5u /* more than FRAME_MAX_WIRE bytes without a delimiter: dropped */

/* A command frame is 9 wire bytes; anything longer than the largest frame is not one of ours. */
#define CMD_BUFFER_LEN FRAME_MAX_WIRE

typedef struct cmd_command {
    uint8_t id;
    uint8_t tag;
    uint16_t arg;
} cmd_command;

typedef struct cmd_parser {
    uint8_t buf[CMD_BUFFER_LEN];
    uint8_t len;
    uint8_t overrun; /* dropping bytes until the next delimiter */
} cmd_parser;

void cmd_parser_init(cmd_parser *p);
/* Feed one received byte; returns a CMD_FEED_* verdict, filling *out on CMD_FEED_COMMAND. */
uint8_t cmd_parser_feed(cmd_parser *p, uint8_t byte, cmd_command *out);
/* sizeof(cmd_parser), for hosts that allocate it opaquely (ctypes). */
uint16_t cmd_parser_size(void);
/* 1 if the id is one of the commands of protocol v1. */
uint8_t cmd_is_known(uint8_t id);

#endif
