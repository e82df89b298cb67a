#define _GNU_SOURCE
#include "pty_bridge.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include <avr_uart.h>
#include <sim_io.h>

volatile sig_atomic_t bridge_stop_requested;

static void from_uart(struct avr_irq_t *irq, uint32_t value, void *param)
{
    pty_bridge *b = param;
    (void)irq;
    b->out[b->out_head & (BRIDGE_OUT_SIZE - 1u)] = (uint8_t)value;
    b->out_head++;
    b->bytes_out++;
}

static void uart_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    ((pty_bridge *)param)->xon = 1;
}

static void uart_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    ((pty_bridge *)param)->xon = 0;
}

int bridge_open(pty_bridge *b, avr_t *avr)
{
    static const char *names[3] = {"8<bridge.in", "8<bridge.xon", "8<bridge.xoff"};
    struct termios tio;
    uint32_t flags = 0;
    memset(b, 0, sizeof *b);
    if (openpty(&b->master, &b->slave, b->path, NULL, NULL) != 0) {
        perror("openpty");
        return -1;
    }
    tcgetattr(b->slave, &tio);
    cfmakeraw(&tio);
    tcsetattr(b->slave, TCSANOW, &tio);
    fcntl(b->master, F_SETFL, fcntl(b->master, F_GETFL) | O_NONBLOCK);

    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_POLL_SLEEP | AVR_UART_FLAG_STDIO);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

    b->irq = avr_alloc_irq(&avr->irq_pool, 0, 3, names);
    avr_irq_register_notify(b->irq + 0, from_uart, b);
    avr_irq_register_notify(b->irq + 1, uart_xon, b);
    avr_irq_register_notify(b->irq + 2, uart_xoff, b);
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), b->irq + 0);
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), b->irq + 1);
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), b->irq + 2);
    b->uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    b->xon = 1;
    return 0;
}

static void read_host(pty_bridge *b)
{
    ssize_t n;
    if (b->in_pos < b->in_len || b->host_gone)
        return;
    n = read(b->master, b->in, sizeof b->in);
    if (n > 0) {
        b->in_len = (uint32_t)n;
        b->in_pos = 0;
        b->bytes_in += (uint64_t)n;
    } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        b->host_gone = 1; /* EIO: the last host file descriptor was closed */
    }
}

int bridge_wait_for_host(pty_bridge *b)
{
    struct pollfd p = {b->master, POLLIN, 0};
    while (b->in_len == 0 && !b->host_gone) {
        if (bridge_stop_requested)
            return -1;
        if (poll(&p, 1, -1) < 0 && errno != EINTR)
            return -1;
        if (!bridge_stop_requested)
            read_host(b);
    }
    /* From now on the host alone holds the slave side: its close is our signal to stop. */
    close(b->slave);
    b->slave = -1;
    return b->host_gone ? -1 : 0;
}

void bridge_pump(pty_bridge *b)
{
    while (b->out_tail != b->out_head && !b->host_gone) {
        uint32_t at = b->out_tail & (BRIDGE_OUT_SIZE - 1u);
        uint32_t run = b->out_head - b->out_tail;
        ssize_t n;
        if (run > BRIDGE_OUT_SIZE - at)
            run = BRIDGE_OUT_SIZE - at;
        n = write(b->master, b->out + at, run);
        if (n > 0) {
            b->out_tail += (uint32_t)n;
        } else {
            if (n < 0 && errno == EIO)
                b->host_gone = 1;
            break; /* EAGAIN: the host has not read yet */
        }
    }
    read_host(b);
    while (b->in_pos < b->in_len && b->xon) {
        avr_raise_irq(b->uart_input, b->in[b->in_pos++]);
    }
}

uint32_t bridge_pending(const pty_bridge *b)
{
    return b->out_head - b->out_tail;
}

void bridge_wait(pty_bridge *b, int timeout_ms)
{
    struct pollfd p = {b->master, 0, 0};
    if (b->out_tail != b->out_head)
        p.events |= POLLOUT;
    if (b->in_pos >= b->in_len)
        p.events |= POLLIN;
    if (poll(&p, 1, timeout_ms) > 0 && (p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLIN))
        b->host_gone = 1;
}
