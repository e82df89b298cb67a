/* UART0: interrupt-driven transmit ring buffer (whole frames or nothing) and a receive ring. */
#ifndef TILT_UART_H
#define TILT_UART_H
#include <stddef.h>
#include <stdint.h>

/* 115200 (default), 250000, 500000 or 1000000 baud, all with U2X at 16 MHz. */
void uart_init(uint32_t baud);
/* Queue a whole frame; returns 0 (and queues nothing) when the buffer lacks room. */
uint8_t uart_send(const uint8_t *data, uint8_t n);
/* Next received byte into *b; returns 0 when none is waiting. */
uint8_t uart_receive(uint8_t *b);
/* 1 while received bytes wait to be read (call with interrupts off to sleep safely). */
uint8_t uart_receive_pending(void);
/* 1 while bytes wait to be transmitted. */
uint8_t uart_tx_busy(void);

#endif
