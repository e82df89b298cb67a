/*
 * Accelerometer calibration: per-axis offset and scale, out = (raw - offset) * scale.
 *
 * Two ways to solve it, both from sums of raw counts that the caller averaged while still:
 * - level ("flat on the desk"): offsets so that the board reads (0, 0, +1 g); scale kept.
 * - six positions (+x, -x, +y, -y, +z, -z up, in that order): per axis, the offset is the mean
 *   of the +1 g and -1 g readings and the scale maps their difference onto 2 g.
 * Portable C99, integer only. Counts are MPU-6050 at +-4 g (TF_ACCEL_COUNTS_PER_G = 8192/g).
 */
#ifndef ACCEL_CAL_H
#define ACCEL_CAL_H

#include <stdint.h>

typedef struct tf_accel_cal {
    int16_t offset[3];    /* counts subtracted from the raw reading */
    int16_t scale_q14[3]; /* scale applied after the offset, Q14 (16384 = 1.0) */
    uint8_t valid;        /* 1 once solved (or loaded), 0 for identity */
} tf_accel_cal;

/* Result codes of the solvers (0 = ok); the calibration is left unchanged on error. */
#define TF_CAL_OK 0u
#define TF_CAL_BAD_COUNT 1u    /* n is 0 */
#define TF_CAL_NOT_LEVEL 2u    /* the mean is not near (0, 0, +1 g): board not flat / wrong pose */
#define TF_CAL_BAD_RANGE 3u    /* an offset or scale out of the plausible range */

#define TF_CAL_MAX_OFFSET 1638    /* counts: 0.2 g */
#define TF_CAL_SCALE_MIN_Q14 13107 /* 0.8 */
#define TF_CAL_SCALE_MAX_Q14 20480 /* 1.25 */

/* Offsets 0, scales 1.0, valid 0. */
void tf_accel_cal_identity(tf_accel_cal *c);
/* out = round((raw - offset) * scale), saturated to int16. */
void tf_accel_cal_apply(const tf_accel_cal *c, const int16_t raw[3], int16_t out[3]);
/* Flat on the desk: sum of n raw samples; sets offsets (scale kept); 0 ok. */
uint8_t tf_accel_cal_level(tf_accel_cal *c, const int32_t sum[3], uint16_t n);
/* Six positions, poses +x,-x,+y,-y,+z,-z up: sums of n[p] raw samples each; 0 ok. */
uint8_t tf_accel_cal_six(tf_accel_cal *c, const int32_t sum[6][3], const uint16_t n[6]);

#endif /* ACCEL_CAL_H */
