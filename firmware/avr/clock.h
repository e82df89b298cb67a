/* Timer1 sample tick (100-1000 Hz) and the device clock in microseconds since boot. */
#ifndef TILT_CLOCK_H
#define TILT_CLOCK_H
#include <stdint.h>

#define CLOCK_RATE_MIN 100u
#define CLOCK_RATE_MAX 1000u

/* Start the tick at rate_hz (CLOCK_RATE_MIN..CLOCK_RATE_MAX). */
void clock_init(uint16_t rate_hz);
/* Change the tick rate; the microsecond clock runs on without a jump. */
void clock_set_rate(uint16_t rate_hz);
/* Microseconds since boot (wraps after 71.6 min). */
uint32_t clock_us(void);
/* 1 if a tick waits to be taken (call with interrupts off to sleep safely). */
uint8_t clock_ticks_pending(void);
/* Ticks elapsed since the last call (0 when none). */
uint8_t clock_take_ticks(void);

#endif
