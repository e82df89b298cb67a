#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#define TX_SIZE 256u /* power of two: indices are uint8_t and wrap by themselves */
#define RX_SIZE 64u /* a tick (about 1.3 ms) of bytes at 500000 baud, with room */

static uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;
static uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;

void uart_init(uint32_t baud)
{
    /* U2X first: simavr 1.6 recomputes the bit time only when UBRR0L is written. */
    UCSR0A = _BV(U2X0);
    UBRR0H = (uint8_t)(((F_CPU / 8u / baud) - 1u) >> 8);
    UBRR0L = (uint8_t)((F_CPU / 8u / baud) - 1u);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

uint8_t uart_send(const uint8_t *data, uint8_t n)
{
    uint8_t head = tx_head, i;
    uint8_t used = (uint8_t)(head - tx_tail);
    if ((uint16_t)used + n > TX_SIZE - 1u)
        return 0;
    for (i = 0; i < n; i++)
        tx_buf[(uint8_t)(head + i)] = data[i];
    tx_head = (uint8_t)(head + n);
    UCSR0B |= _BV(UDRIE0);
    return 1;
}

uint8_t uart_tx_busy(void)
{
    return (uint8_t)(tx_head != tx_tail);
}

ISR(USART_UDRE_vect)
{
    uint8_t tail = tx_tail;
    if (tail == tx_head) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = tx_buf[tail];
    tx_tail = (uint8_t)(tail + 1u);
}

ISR(USART_RX_vect)
{
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1u) & (RX_SIZE - 1u));
    if (next != rx_tail) { /* full: the byte is lost, the frame fails its CRC and counts in rx_bad */
        rx_buf[rx_head] = b;
        rx_head = next;
    }
}

uint8_t uart_receive(uint8_t *b)
{
    uint8_t tail = rx_tail;
    if (tail == rx_head)
        return 0;
    *b = rx_buf[tail];
    rx_tail = (uint8_t)((tail + 1u) & (RX_SIZE - 1u));
    return 1;
}

uint8_t uart_receive_pending(void)
{
    return (uint8_t)(rx_tail != rx_head);
}
