/* Sensor reads paced by the timer tick: each tick starts the 14-byte burst read of the MPU-6050
 * from the timer interrupt, so the read runs on the TWI interrupt while the main loop still
 * filters and sends the previous reading. */
#ifndef TILT_SAMPLER_H
#define TILT_SAMPLER_H
#include <stdint.h>

typedef struct sampler_reading {
    uint8_t result;     /* TWI_OK, or the TWI error of this read */
    uint16_t tick;      /* tick counter when the read started (wraps) */
    uint32_t t_us;      /* device time of the tick that started the read, microseconds */
    int16_t accel[3];   /* raw counts (valid when result is TWI_OK) */
    int16_t gyro[3];
} sampler_reading;

/* Start (1) or stop (0) reading at every tick. Stopping waits for a read in flight to end. */
void sampler_arm(uint8_t on);
/* Called by the timer interrupt at each tick, with the tick's device time. */
void sampler_on_tick(uint32_t t_us);
/* 1 when a reading waits to be taken (call with interrupts off to sleep safely). */
uint8_t sampler_ready(void);
/* Take the finished reading into *r; returns 0 when none is ready. The next tick may then start
 * a new read. A tick that finds the previous reading not yet taken starts none (the main loop
 * fell behind); one that finds a read still running gives it up as TWI_TIMEOUT (bus stuck), and
 * taking that result clears the bus and starts the read of the latest tick at once. */
uint8_t sampler_take(sampler_reading *r);

#endif
