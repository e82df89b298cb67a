/* Cycle cost of tf_update on the ATmega328P: runs the filter on 2400 generated samples (2 s of
 * start-up learning, then a board turning slowly with its accelerometer alternately accepted and
 * rejected), timing each call with Timer1 at the CPU clock. The results land in `tf_cycles`,
 * which the simavr host (host_main.c) reads when the program sleeps with interrupts off. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "tilt_filter.h"

typedef struct cycle_stats {
    uint32_t sum;
    uint16_t max;
    uint16_t n;
} cycle_stats;

/* [0] learning, [1] accelerometer used, [2] accelerometer rejected; [3].max = timer overhead */
volatile cycle_stats tf_cycles[4];

static tf_filter filter;

static uint16_t timed_update(const int16_t a[3], const int16_t g[3])
{
    uint16_t t0, t1;
    t0 = TCNT1;
    tf_update(&filter, a, g);
    t1 = TCNT1;
    return (uint16_t)(t1 - t0);
}

int main(void)
{
    int16_t a[3], g[3];
    uint16_t i, c, overhead;
    int16_t phase = 0, step = 7;
    TCCR1A = 0;
    TCCR1B = _BV(CS10); /* no prescaler: one count per cycle */
    {
        uint16_t t0 = TCNT1, t1 = TCNT1;
        overhead = (uint16_t)(t1 - t0);
    }
    tf_cycles[3].max = overhead;
    tf_init(&filter, 200);
    for (i = 0; i < 2400; i++) {
        phase = (int16_t)(phase + step);
        if (phase > 900 || phase < -900)
            step = (int16_t)-step;
        /* still (bias only, a little noise) while learning, then turning at about 3 deg/s */
        g[0] = (int16_t)(131 + (i >= 400 ? step * 30 : (phase & 3)));
        g[1] = (int16_t)(-197 + (i >= 400 ? (phase >> 4) : 0));
        g[2] = 98;
        a[0] = (int16_t)(i >= 400 ? phase : (phase & 3)); /* still while learning: a 2 s still stretch */
        a[1] = (int16_t)(i >= 400 ? -phase / 2 : 0);
        a[2] = 8150;
        if (i >= 400 && (i & 3) == 3)
            a[2] = 11000; /* |a| = 1.35 g: rejected */
        c = (uint16_t)(timed_update(a, g) - overhead);
        {
            uint8_t k = (uint8_t)((tf_flags(&filter) & TF_FLAG_GYRO_BIAS_LEARNING) ? 0
                                   : (tf_flags(&filter) & TF_FLAG_ACCEL_REJECTED) ? 2 : 1);
            tf_cycles[k].sum += c;
            tf_cycles[k].n++;
            if (c > tf_cycles[k].max)
                tf_cycles[k].max = c;
        }
    }
    cli();
    sleep_enable();
    sleep_cpu(); /* simavr: sleeping with interrupts off ends the run */
    return 0;
}
