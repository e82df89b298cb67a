/* Single-threaded bridge between simavr's UART0 and a pseudo-terminal, with backpressure:
 * the caller stops stepping the CPU while too many board bytes wait for the host. */
#ifndef TILT_EMU_PTY_BRIDGE_H
#define TILT_EMU_PTY_BRIDGE_H
#include <signal.h>
#include <stddef.h>
#include <stdint.h>

#include <sim_avr.h>
#include <sim_irq.h>

#define BRIDGE_OUT_SIZE 65536u /* power of two */
#define BRIDGE_HIGH_WATER 4096u /* stop the CPU above this many unsent bytes */

typedef struct pty_bridge {
    int master, slave;
    char path[64];
    avr_irq_t *irq; /* [0] byte from the UART, [1] XON, [2] XOFF */
    avr_irq_t *uart_input;
    uint8_t out[BRIDGE_OUT_SIZE];
    uint32_t out_head, out_tail;
    uint8_t in[256];
    uint32_t in_len, in_pos;
    int xon;
    int host_gone;
    uint64_t bytes_out, bytes_in;
} pty_bridge;

/* Set (by a signal handler) to end the wait for the host and the run. */
extern volatile sig_atomic_t bridge_stop_requested;

/* Open the pty (raw) and hook UART0; returns 0, or -1 with a message on stderr. */
int bridge_open(pty_bridge *b, avr_t *avr);
/* Block until the host sends its first byte (kept for the UART); returns 0, -1 if it hung up or
 * a stop was requested. */
int bridge_wait_for_host(pty_bridge *b);
/* Move bytes both ways without blocking. */
void bridge_pump(pty_bridge *b);
/* Unsent board bytes. */
uint32_t bridge_pending(const pty_bridge *b);
/* Wait up to timeout_ms for the pty to accept output or offer input. */
void bridge_wait(pty_bridge *b, int timeout_ms);

#endif
