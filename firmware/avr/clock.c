#include "clock.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "sampler.h"

/* Prescaler 8: the timer counts half microseconds at 16 MHz. */
#define COUNTS_PER_SECOND (F_CPU / 8u)

static volatile uint32_t us_at_tick;  /* microseconds at the last compare match */
static volatile uint8_t half_us_left; /* odd half microsecond carried to the next tick */
static volatile uint8_t ticks;

static uint16_t period_counts(uint16_t rate_hz)
{
    return (uint16_t)((COUNTS_PER_SECOND + rate_hz / 2u) / rate_hz);
}

void clock_init(uint16_t rate_hz)
{
    TCCR1A = 0;
    TCCR1B = _BV(WGM12) | _BV(CS11); /* CTC on OCR1A, clk/8 */
    OCR1A = (uint16_t)(period_counts(rate_hz) - 1u);
    TCNT1 = 0;
    TIFR1 = _BV(OCF1A);
    TIMSK1 = _BV(OCIE1A);
}

void clock_set_rate(uint16_t rate_hz)
{
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        uint16_t now = TCNT1;
        uint16_t total = (uint16_t)(now + half_us_left);
        /* Close the current partial period so the clock does not jump. */
        us_at_tick += total / 2u;
        half_us_left = (uint8_t)(total & 1u);
        TCNT1 = 0;
        OCR1A = (uint16_t)(period_counts(rate_hz) - 1u);
        TIFR1 = _BV(OCF1A);
    }
}

ISR(TIMER1_COMPA_vect)
{
    uint16_t total = (uint16_t)(OCR1A + 1u + half_us_left);
    us_at_tick += total / 2u;
    half_us_left = (uint8_t)(total & 1u);
    if (ticks != 0xFF)
        ticks++;
    sampler_on_tick(us_at_tick);
}

uint32_t clock_us(void)
{
    uint32_t us;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        uint16_t now = TCNT1;
        /* A compare match pending (interrupts off): the counter has wrapped, count its period. */
        if ((TIFR1 & _BV(OCF1A)) && now < (OCR1A >> 1))
            now = (uint16_t)(now + OCR1A + 1u);
        us = us_at_tick + (uint32_t)((now + half_us_left) / 2u);
    }
    return us;
}

uint8_t clock_take_ticks(void)
{
    uint8_t n;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        n = ticks;
        ticks = 0;
    }
    return n;
}

uint8_t clock_ticks_pending(void)
{
    return (uint8_t)(ticks != 0);
}
