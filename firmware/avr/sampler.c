#include "sampler.h"

#include <util/atomic.h>

#include "mpu6050.h"
#include "twi.h"

static volatile uint8_t armed;
static volatile uint16_t tick_count, read_tick;
static volatile uint32_t read_t_us, tick_us;
static uint8_t raw[MPU_DATA_LEN];

void sampler_arm(uint8_t on)
{
    armed = on;
    if (!on) {
        /* A read in flight ends within a tick (done, or given up as stuck). */
        while (twi_async_state() == TWI_ASYNC_BUSY)
            ;
        if (twi_async_state() == TWI_ASYNC_DONE) {
            if (twi_async_result() == TWI_TIMEOUT)
                twi_bus_clear();
            twi_async_release();
        }
    }
}

/* Start the read of the latest tick (interrupts off). */
static void start_read(void)
{
    read_tick = tick_count;
    read_t_us = tick_us;
    twi_async_start(MPU_ADDR, MPU_DATA_REG, raw, MPU_DATA_LEN);
}

void sampler_on_tick(uint32_t t_us)
{
    uint8_t state = twi_async_state();
    tick_count++;
    tick_us = t_us;
    if (state == TWI_ASYNC_BUSY)
        twi_async_abort(); /* a whole tick without an end: the bus is stuck (sampler_take restarts) */
    else if (armed && state == TWI_ASYNC_IDLE)
        start_read();
    /* DONE: the main loop has not taken the last reading yet, so this tick is missed. */
}

uint8_t sampler_ready(void)
{
    return (uint8_t)(twi_async_state() == TWI_ASYNC_DONE);
}

uint8_t sampler_take(sampler_reading *r)
{
    if (twi_async_state() != TWI_ASYNC_DONE)
        return 0;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        r->tick = read_tick;
        r->t_us = read_t_us;
    }
    mpu_decode(raw, r->accel, r->gyro);
    r->result = twi_async_result();
    if (r->result == TWI_TIMEOUT)
        twi_bus_clear(); /* before the next read */
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        twi_async_release(); /* from here the next tick may read into raw again */
        /* The tick that gave a stuck read up started none: start its read now, so that the
         * failures needed to call the sensor lost come a tick apart (30 ms at 100 Hz). */
        if (r->result == TWI_TIMEOUT && armed)
            start_read();
    }
    return 1;
}
