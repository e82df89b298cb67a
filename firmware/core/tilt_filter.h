/*
 * Tilt filter: gyroscope and accelerometer fused into the gravity direction in the board frame.
 *
 * The state is the gravity vector itself (unit, pointing down, board frame), never Euler angles,
 * so a yaw turn while tilted and any attitude are handled alike. Each update
 *  - integrates the bias-corrected gyroscope: trapezoid of this and the previous sample, the
 *    vector rotated by Rodrigues' formula to third order in the step angle, renormalised by a
 *    Newton step on the full Q30 state (a second one after a large step), so that the Q14 output is
 *    within its rounding (0.87 LSB) of unit length;
 *  - pulls the vector toward the measured accelerometer direction m with a Mahony-style PI term
 *    on the error axis m x g (Kp 0.5 rad/s; 5 rad/s during the start-up and a recovery; right
 *    after a start the estimate is the running mean of the directions);
 *  - ignores the accelerometer while |a| is outside 0.9 .. 1.1 g or m is more than 10 deg off
 *    the estimate (ACCEL_REJECTED); after 2 s of continuous rejection, or a gyro sample at the end
 *    of its range, or 1/4 s of the estimate more than 2 deg off m on a board STILL for 1 s (so not
 *    accelerating), the direction gate opens with the fast gain (RECOVERING) until the estimate
 *    is within 0.5 deg;
 *  - learns the gyro bias at start-up from still stretches only, so a board moved while it boots
 *    (picked up, tilted around by hand, put down) is right as soon as it is held still: a stretch
 *    is the run of samples since the board was last seen moving (a rate 3 deg/s or an
 *    accelerometer axis 0.03 g off the stretch's running mean, or |a| off 1 g). The estimate
 *    starts from the first plausible accelerometer sample; while no stretch has lasted 2 s
 *    (GYRO_BIAS_LEARNING, fast gain) a stretch of 1/8 s (2^k samples) sets the bias to its gyro
 *    mean (refreshed at 2^k samples) and restarts the estimate from its mean accelerometer
 *    direction (RECOVERING for 1/2 s); a stretch of 2 s ends the learning. Motion before that
 *    leaves the bias of the last refresh. Then the integral term (Ki 0.005 rad/s^2) and, once still
 *    for 1 s (every rate within 1.94 deg/s of the bias: STILL), a low-pass toward the rate (8 s).
 *
 * Portable C99, <stdint.h> only, fixed point only (no float): the AVR build and the host build
 * give bit-identical results. Every product in the hot path has 16-bit operands (16x16->32, the
 * ATmega328P's hardware multiply); 64-bit arithmetic only in tf_set_rate and tf_gyro_bias_q16.
 * About 7,500 cycles (0.47 ms at 16 MHz) per update on the ATmega328P (`droplet-rig bench accuracy`).
 */
#ifndef TILT_FILTER_H
#define TILT_FILTER_H

#include <stdint.h>

#define TF_ACCEL_COUNTS_PER_G 8192      /* MPU-6050 at +-4 g */
#define TF_GYRO_COUNTS_PER_DPS_X10 655  /* +-500 deg/s: 65.5 counts per deg/s */

/* tf_flags() bits, the same bit positions as the SAMPLE flags of docs/protocol.md. */
#define TF_FLAG_ACCEL_REJECTED 0x01u     /* accelerometer not used this step */
#define TF_FLAG_GYRO_BIAS_LEARNING 0x02u /* start-up: no 2 s still stretch yet (bias not final) */
#define TF_FLAG_STILL 0x04u              /* board still: gyro bias tracking active */
#define TF_FLAG_RECOVERING 0x80u         /* re-converging (start, reset, long rejection) */

#define TF_RATE_MIN_HZ 100u
#define TF_RATE_MAX_HZ 1000u

typedef struct tf_filter {
    int32_t g_q30[3];        /* gravity direction (down), board frame, Q30 unit vector */
    int32_t bias_step[3];    /* gyro bias as the angle it adds per step, rad Q32 */
    int32_t half_prev[3];    /* previous sample's half-step angle, rad Q32 (trapezoid) */
    uint16_t bias_frac[3];   /* bias_step's fraction below one unit, in 2^-16 units */
    int32_t learn_sum[3];    /* gyro sum of the current still stretch (start-up), counts */
    int32_t learn_acc[3];    /* accelerometer sum of the same stretch, counts */
    int32_t half_c;          /* half-step angle per gyro count, rad Q32 * 2^16 (= dt/2 * scale) */
    int32_t bias_max;        /* bias clamp (4096 counts), rad Q32 per step */
    int32_t still_max;       /* still: |rate - bias| below this (127 counts), rad Q32 per step */
    int16_t kp13;            /* proportional gain * dt * 2^19 (error in Q13) */
    int16_t kp_fast13;       /* start-up / recovery gain * dt * 2^19 */
    int16_t ki13;            /* integral gain * dt^2 * 2^35 */
    int16_t still_alpha16;   /* still-tracker low-pass factor per sample, Q16 */
    uint16_t rate_hz;        /* sample rate, Hz */
    uint16_t learn_n;        /* samples in the current still stretch (start-up) */
    uint16_t learn_target;   /* still stretch that ends the start-up learning (2 s) */
    uint16_t learn_snap;     /* still stretch from which its means are used (a power of two) */
    uint16_t still_n;        /* consecutive still samples */
    uint16_t reject_n;       /* consecutive samples with the accelerometer rejected */
    uint16_t disagree_n;     /* consecutive still samples with the estimate 2 deg off the accel */
    uint16_t fast_n;         /* samples left with the fast gain after an (re)initialisation */
    uint16_t avg_n;          /* accelerometer samples averaged since the start, 0 once done */
    uint8_t initialised;     /* g_q30 holds an estimate */
    uint8_t have_prev;       /* half_prev is valid */
    uint8_t learning;        /* start-up: no 2 s still stretch seen yet */
    uint8_t recovering;      /* direction gate open until the estimate agrees with the accel */
    uint8_t flags;           /* TF_FLAG_* of the last update */
} tf_filter;

/* Initialise for rate_hz (clamped to 100..1000 Hz); starts the start-up gyro-bias learning. */
void tf_init(tf_filter *f, uint16_t rate_hz);
/* Change the sample rate (Hz, clamped to 100..1000) keeping the estimate and the gyro bias. */
void tf_set_rate(tf_filter *f, uint16_t rate_hz);
/* After sensor loss: re-initialise the estimate from the next accelerometer sample, keep the bias. */
void tf_reset(tf_filter *f);
/* One step: accel counts (calibrated, 8192/g), gyro counts (65.5 per deg/s), board frame. */
void tf_update(tf_filter *f, const int16_t accel[3], const int16_t gyro[3]);
/* Gravity direction (down), board frame, unit vector in Q14 (16384 = 1.0). */
void tf_gravity_q14(const tf_filter *f, int16_t out[3]);
/* Gravity direction (down), board frame, unit vector in Q30 (host checks, full resolution). */
void tf_gravity_q30(const tf_filter *f, int32_t out[3]);
/* TF_FLAG_* bits of the last update: ACCEL_REJECTED, GYRO_BIAS_LEARNING, STILL, RECOVERING. */
uint8_t tf_flags(const tf_filter *f);
/* The accelerometer calibration changed (LEVEL, six-position save or clear): pull toward the
 * accelerometer with the fast gain for 1/2 s (RECOVERING), keeping the estimate and the bias. */
void tf_reconverge(tf_filter *f);
/* Set the gyro bias (counts) and end the start-up learning (e.g. after CALIBRATE_GYRO). */
void tf_set_gyro_bias(tf_filter *f, const int16_t bias_counts[3]);
/* Current gyro bias estimate, counts in Q16. */
void tf_gyro_bias_q16(const tf_filter *f, int32_t out[3]);
/* sizeof(tf_filter), for hosts that allocate it opaquely (the Python binding). */
uint16_t tf_filter_size(void);

#endif /* TILT_FILTER_H */
