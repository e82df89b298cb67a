/* Droplet Rig board firmware: MPU-6050 -> tilt filter -> SAMPLE frames on the UART, STATUS once
 * a second and at once on sensor loss, host commands of docs/protocol.md answered with ACKs. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "accel_cal.h"
#include "clock.h"
#include "command.h"
#include "frame.h"
#include "mpu6050.h"
#include "sampler.h"
#include "settings.h"
#include "tilt_filter.h"
#include "twi.h"
#include "uart.h"

#define FW_MAJOR 1u
#define FW_MINOR 0u
#define FW_PATCH 0u
#ifndef TILT_BOARD_NAME
#define TILT_BOARD_NAME "uno"
#endif
#define DEFAULT_RATE_HZ 200u

#define LOST_AFTER_FAILS 3u        /* consecutive failed reads: at 100 Hz, 20 ms after the first */
#define RETRY_US 100000UL          /* while lost, look for the sensor every 100 ms */
#define SETTLE_US 50000UL          /* after set-up, let the gyro start (30 ms typical) before use */
#define STATUS_PERIOD_US 1000000UL
/* Line time per SAMPLE frame with 10 % to spare: 31 bytes of 10 bits, / 0.9, in bit times. */
#define SAMPLE_BITS_WITH_MARGIN 345u
/* SAMPLE frames per second the CPU sends beside the sensor read and filter step at every tick:
 * a tick costs about 11k cycles, a SAMPLE (frame, 31 UART interrupts) about 5.6k more, so a
 * 1000 Hz tick sending every sample would need 103 % of the 16 MHz CPU; at 800 a second, 83 %. */
#ifndef TILT_SAMPLE_MAX_HZ_CPU
#define TILT_SAMPLE_MAX_HZ_CPU 800u
#endif
/* Still during a calibration window: spread (max - min) of each axis below these counts. */
#define STILL_ACCEL_SPREAD 820     /* 0.1 g */
#define STILL_GYRO_SPREAD 330      /* 5 deg/s */

enum { CAL_NONE, CAL_LEVEL, CAL_GYRO, CAL_POSE };

typedef struct calibration_window {
    uint8_t kind, command, tag, pose;
    uint16_t n, target;
    int32_t sum[3];            /* accel (LEVEL, POSE) or gyro (GYRO) raw counts */
    int16_t lo[6], hi[6];      /* accel x,y,z then gyro x,y,z */
} calibration_window;

static tf_filter filter;
static tf_accel_cal accel_cal;
static cmd_parser parser;
static calibration_window window;
static int32_t pose_sum[6][3];
static uint16_t pose_n[6];

static uint16_t rate_hz = DEFAULT_RATE_HZ; /* the tick: sensor read and filter step */
static uint8_t output_divider = 1;          /* a SAMPLE every output_divider ticks */
static uint8_t output_phase;                /* ticks since the last SAMPLE, 0..output_divider-1 */
static uint8_t who_am_i, sensor_ok, reading, resync, read_fails, streaming = 1, tx_overflow,
    watchdog_reset;
static uint16_t seq, last_tick, i2c_errors, sensor_resets, tx_dropped, rx_bad;
static uint32_t last_status_us, last_retry_us, settle_from_us;

uint8_t saved_mcusr __attribute__((section(".noinit")));

/* Runs before main: keep the reset cause and stop a watchdog that survived the reset. */
void early_wdt_off(void) __attribute__((naked, used, section(".init3")));
void early_wdt_off(void)
{
    saved_mcusr = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

static void count(uint16_t *counter)
{
    if (*counter != 0xFFFFu)
        (*counter)++;
}

static void count_by(uint16_t *counter, uint16_t n)
{
    *counter = (uint16_t)(*counter > 0xFFFFu - n ? 0xFFFFu : *counter + n);
}

/* The smallest divider that keeps the SAMPLE stream within the line's and the CPU's capacity. */
static void set_tick_rate(uint16_t hz)
{
    uint8_t for_cpu = (uint8_t)((hz + TILT_SAMPLE_MAX_HZ_CPU - 1u) / TILT_SAMPLE_MAX_HZ_CPU);
    rate_hz = hz;
    output_divider = (uint8_t)(((uint32_t)hz * SAMPLE_BITS_WITH_MARGIN + TILT_UART_BAUD - 1u)
                               / TILT_UART_BAUD);
    if (output_divider < for_cpu)
        output_divider = for_cpu;
    output_phase = (uint8_t)(output_divider - 1u); /* the next tick sends */
}

static void send(const uint8_t *frame, uint8_t n)
{
    if (!uart_send(frame, n)) {
        count(&tx_dropped);
        tx_overflow = 1;
    }
}

static void send_hello(void)
{
    uint8_t out[FRAME_MAX_WIRE];
    frame_hello h;
    h.fw_major = FW_MAJOR;
    h.fw_minor = FW_MINOR;
    h.fw_patch = FW_PATCH;
    h.who_am_i = sensor_ok ? who_am_i : 0;
    h.rate_hz = (uint16_t)(rate_hz / output_divider); /* SAMPLE frames per second */
    h.baud = TILT_UART_BAUD;
    h.name = TILT_BOARD_NAME;
    send(out, (uint8_t)frame_encode_hello(&h, out));
}

static void send_status(uint32_t now_us)
{
    uint8_t out[FRAME_MAX_WIRE];
    frame_status s;
    s.t_us = now_us;
    s.i2c_errors = i2c_errors;
    s.sensor_resets = sensor_resets;
    s.tx_dropped = tx_dropped;
    s.rx_bad = rx_bad;
    s.flags = (uint8_t)((sensor_ok ? 0 : STATUS_SENSOR_LOST) | (streaming ? STATUS_STREAMING : 0)
                        | (watchdog_reset ? STATUS_WATCHDOG_RESET : 0)
                        | (accel_cal.valid ? STATUS_ACCEL_CAL_VALID : 0));
    send(out, (uint8_t)frame_encode_status(&s, out));
    last_status_us = now_us;
}

static void send_ack(uint8_t command, uint8_t tag, uint8_t result)
{
    uint8_t out[FRAME_MAX_WIRE];
    send(out, (uint8_t)frame_encode_ack(command, tag, result, out));
}

static void start_window(const cmd_command *c, uint8_t kind, uint16_t seconds)
{
    uint8_t i;
    window.kind = kind;
    window.command = c->id;
    window.tag = c->tag;
    window.pose = (uint8_t)c->arg;
    window.n = 0;
    window.target = (uint16_t)(rate_hz * seconds);
    for (i = 0; i < 3; i++)
        window.sum[i] = 0;
    for (i = 0; i < 6; i++) {
        window.lo[i] = 32767;
        window.hi[i] = -32768;
    }
}

static uint8_t window_still(void)
{
    uint8_t i;
    for (i = 0; i < 6; i++) {
        int32_t spread = (int32_t)window.hi[i] - window.lo[i];
        if (spread > (i < 3 ? STILL_ACCEL_SPREAD : STILL_GYRO_SPREAD))
            return 0;
    }
    return 1;
}

static uint8_t finish_window(void)
{
    uint8_t i;
    if (!window_still())
        return ACK_NOT_STILL;
    if (window.kind == CAL_GYRO) {
        int16_t bias[3];
        for (i = 0; i < 3; i++) {
            int32_t s = window.sum[i], half = window.n / 2;
            bias[i] = (int16_t)((s >= 0 ? s + half : s - half) / (int32_t)window.n);
        }
        tf_set_gyro_bias(&filter, bias);
        return ACK_OK;
    }
    if (window.kind == CAL_LEVEL) {
        tf_accel_cal c = accel_cal;
        if (!c.valid)
            tf_accel_cal_identity(&c);
        if (tf_accel_cal_level(&c, window.sum, window.n) != TF_CAL_OK)
            return ACK_BAD_ARGUMENT;
        c.valid = 1;
        accel_cal = c;
        settings_save_accel_cal(&accel_cal);
        tf_reconverge(&filter);
        return ACK_OK;
    }
    for (i = 0; i < 3; i++)
        pose_sum[window.pose][i] = window.sum[i];
    pose_n[window.pose] = window.n;
    return ACK_OK;
}

static void feed_window(const int16_t raw_accel[3], const int16_t gyro[3])
{
    uint8_t i;
    if (window.kind == CAL_NONE)
        return;
    for (i = 0; i < 6; i++) {
        int16_t v = i < 3 ? raw_accel[i] : gyro[i - 3];
        if (v < window.lo[i])
            window.lo[i] = v;
        if (v > window.hi[i])
            window.hi[i] = v;
    }
    for (i = 0; i < 3; i++)
        window.sum[i] += window.kind == CAL_GYRO ? gyro[i] : raw_accel[i];
    if (++window.n >= window.target) {
        uint8_t result = finish_window();
        window.kind = CAL_NONE;
        send_ack(window.command, window.tag, result);
    }
}

static uint8_t save_six_pose(void)
{
    tf_accel_cal c;
    uint8_t p;
    for (p = 0; p < 6; p++)
        if (pose_n[p] == 0)
            return ACK_BAD_ARGUMENT;
    tf_accel_cal_identity(&c);
    if (tf_accel_cal_six(&c, (const int32_t(*)[3])pose_sum, pose_n) != TF_CAL_OK)
        return ACK_BAD_ARGUMENT;
    c.valid = 1;
    accel_cal = c;
    settings_save_accel_cal(&accel_cal);
    tf_reconverge(&filter);
    return ACK_OK;
}

/* Handle one command; returns the ACK result, or 0xFF when the ACK comes later (calibrations). */
static uint8_t dispatch(const cmd_command *c)
{
    switch (c->id) {
    case CMD_REQUEST_HELLO:
        send_hello();
        return ACK_OK;
    case CMD_SET_RATE:
        if (c->arg < CLOCK_RATE_MIN || c->arg > CLOCK_RATE_MAX)
            return ACK_BAD_ARGUMENT;
        if (window.kind != CAL_NONE)
            return ACK_BUSY;
        set_tick_rate(c->arg);
        clock_set_rate(rate_hz);
        tf_set_rate(&filter, rate_hz);
        return ACK_OK;
    case CMD_START:
        streaming = 1;
        return ACK_OK;
    case CMD_STOP:
        streaming = 0;
        return ACK_OK;
    case CMD_ACCEL_CAL_SAVE:
        return window.kind != CAL_NONE ? ACK_BUSY : save_six_pose();
    case CMD_ACCEL_CAL_CLEAR:
        if (window.kind != CAL_NONE)
            return ACK_BUSY;
        tf_accel_cal_identity(&accel_cal);
        settings_clear_accel_cal();
        tf_reconverge(&filter);
        return ACK_OK;
    default: /* LEVEL, CALIBRATE_GYRO, ACCEL_CAL_POSE: averaging windows */
        if (c->id == CMD_ACCEL_CAL_POSE && c->arg > 5)
            return ACK_BAD_ARGUMENT;
        if (window.kind != CAL_NONE)
            return ACK_BUSY;
        if (!sensor_ok)
            return ACK_SENSOR_LOST;
        if (c->id == CMD_CALIBRATE_GYRO)
            start_window(c, CAL_GYRO, 2);
        else
            start_window(c, c->id == CMD_LEVEL ? CAL_LEVEL : CAL_POSE, 1);
        return 0xFF;
    }
}

static void poll_commands(void)
{
    uint8_t b;
    cmd_command c;
    while (uart_receive(&b)) {
        uint8_t verdict = cmd_parser_feed(&parser, b, &c);
        if (verdict == CMD_FEED_NONE)
            continue;
        if (verdict != CMD_FEED_COMMAND) {
            count(&rx_bad);
        } else if (!cmd_is_known(c.id)) {
            count(&rx_bad);
            send_ack(c.id, c.tag, ACK_UNKNOWN_COMMAND);
        } else {
            uint8_t result = dispatch(&c);
            if (result != 0xFF)
                send_ack(c.id, c.tag, result);
        }
    }
}

static uint8_t saturated(const int16_t v[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++)
        if (v[i] == 32767 || v[i] == -32768)
            return 1;
    return 0;
}

static void emit_sample(uint32_t t_us, const int16_t raw_accel[3], const int16_t gyro[3])
{
    uint8_t out[FRAME_MAX_WIRE], i;
    frame_sample s;
    s.seq = seq++;
    s.t_us = t_us;
    tf_gravity_q14(&filter, s.gravity_q14);
    for (i = 0; i < 3; i++) {
        s.accel[i] = raw_accel[i];
        s.gyro[i] = gyro[i];
    }
    s.flags = (uint8_t)(tf_flags(&filter) | (accel_cal.valid ? SAMPLE_ACCEL_CALIBRATED : 0)
                        | (saturated(gyro) ? SAMPLE_GYRO_SATURATED : 0)
                        | (saturated(raw_accel) ? SAMPLE_ACCEL_SATURATED : 0)
                        | (tx_overflow ? SAMPLE_TX_OVERFLOW : 0));
    if (uart_send(out, (uint8_t)frame_encode_sample(&s, out))) {
        tx_overflow = 0;
    } else {
        count(&tx_dropped);
        tx_overflow = 1;
    }
}

static void sensor_lost(uint32_t now_us)
{
    sensor_ok = 0;
    reading = 0;
    last_retry_us = now_us;
    if (window.kind != CAL_NONE) {
        window.kind = CAL_NONE;
        send_ack(window.command, window.tag, ACK_SENSOR_LOST);
    }
    send_status(now_us);
    sampler_arm(0); /* after the STATUS: this waits for a read in flight (at most a tick) */
}

static void look_for_sensor(uint32_t now_us)
{
    if (now_us - last_retry_us < RETRY_US)
        return;
    last_retry_us = now_us;
    twi_bus_clear();
    who_am_i = mpu_init();
    if (!who_am_i) {
        count(&i2c_errors);
        return;
    }
    sensor_ok = 1;
    read_fails = 0;
    settle_from_us = now_us;
    count(&sensor_resets);
    tf_reset(&filter);
    send_status(now_us);
}

/* A tick while the sensor is not being read: look for a lost one, or wait for it to settle. */
static void idle_tick(uint32_t now)
{
    if (!sensor_ok) {
        look_for_sensor(now);
    } else if (now - settle_from_us >= SETTLE_US) {
        /* the gyro has started: read the sensor at every tick from now on */
        reading = 1;
        resync = 1;
        sampler_arm(1);
    }
}

/* One finished sensor read: filter step at every tick, a SAMPLE every output_divider ticks. */
static void use_reading(const sampler_reading *r)
{
    int16_t accel[3];
    /* Ticks since the previous reading; more than one when the CPU fell behind. */
    uint16_t elapsed = resync ? 1u : (uint16_t)(r->tick - last_tick);
    resync = 0;
    last_tick = r->tick;
    if (elapsed > 1u)
        count_by(&tx_dropped, (uint16_t)(elapsed - 1u));
    if (r->result != TWI_OK) {
        count(&i2c_errors); /* a stuck bus was already cleared by sampler_take */
        if (++read_fails >= LOST_AFTER_FAILS)
            sensor_lost(r->t_us);
        return;
    }
    read_fails = 0;
    tf_accel_cal_apply(&accel_cal, r->accel, accel);
    tf_update(&filter, accel, r->gyro);
    elapsed += output_phase;
    output_phase = (uint8_t)(elapsed % output_divider);
    if (streaming && elapsed >= output_divider) {
        /* An output slot lost to missed ticks uses up its sequence number: the host sees a gap. */
        seq = (uint16_t)(seq + elapsed / output_divider - 1u);
        emit_sample(r->t_us, r->accel, r->gyro);
    }
    feed_window(r->accel, r->gyro);
}

int main(void)
{
    watchdog_reset = (uint8_t)((saved_mcusr & _BV(WDRF)) != 0);
    wdt_enable(WDTO_250MS);
    uart_init(TILT_UART_BAUD);
    twi_init();
    cmd_parser_init(&parser);
    settings_load_accel_cal(&accel_cal);
    set_tick_rate(DEFAULT_RATE_HZ);
    tf_init(&filter, rate_hz);
    clock_init(rate_hz);
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();

    who_am_i = mpu_init();
    sensor_ok = who_am_i != 0;
    settle_from_us = clock_us();
    send_hello();
    send_status(clock_us());
    if (!sensor_ok)
        count(&i2c_errors);

    for (;;) {
        sampler_reading r;
        uint8_t ticks;
        wdt_reset();
        poll_commands();
        ticks = clock_take_ticks();
        if (reading ? sampler_take(&r) : ticks) {
            /* every interrupt wakes the loop (each UART and TWI byte): only a tick's work gets here */
            uint32_t now = clock_us();
            if (reading)
                use_reading(&r);
            else
                idle_tick(now);
            if (now - last_status_us >= STATUS_PERIOD_US)
                send_status(now);
        }
        /* Sleep until there is work. Each UART and TWI byte interrupt wakes the CPU: go straight
         * back to sleep then, without a pass through the loop (a pass per byte cost ~1.5k cycles
         * per tick at 1000 Hz). A tick or a received byte comes at least every 10 ms. */
        cli();
        while (!uart_receive_pending() && !(reading ? sampler_ready() : clock_ticks_pending())) {
            sleep_enable();
            sei();
            sleep_cpu();
            sleep_disable();
            cli();
        }
        sei();
    }
}
