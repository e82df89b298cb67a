/* Accelerometer offset and scale calibration (see accel_cal.h). Integer only. */
#include "accel_cal.h"

#define CAL_ONE_G 8192L           /* counts per g at +-4 g */
#define CAL_POSE_MIN 4915L        /* 0.6 g: the axis pointing up (or down) must read at least this */
#define CAL_POSE_MAX_OTHER 3277L  /* 0.4 g: the two horizontal axes must read less than this */

/* round(num / den) for den > 0, halves away from zero. */
static int32_t div_round(int32_t num, int32_t den)
{
    return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

static int32_t abs32(int32_t v)
{
    return v < 0 ? -v : v;
}

void tf_accel_cal_identity(tf_accel_cal *c)
{
    uint8_t i;
    for (i = 0; i < 3; i++) {
        c->offset[i] = 0;
        c->scale_q14[i] = 16384;
    }
    c->valid = 0;
}

void tf_accel_cal_apply(const tf_accel_cal *c, const int16_t raw[3], int16_t out[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++) {
        /* |raw - offset| < 2^16 and scale <= 1.25 * 2^14: the product stays under 2^31. */
        int32_t v = ((int32_t)raw[i] - c->offset[i]) * (int32_t)c->scale_q14[i];
        v = v >= 0 ? (v + 8192L) >> 14 : -((-v + 8192L) >> 14);
        out[i] = (int16_t)(v > 32767L ? 32767L : (v < -32768L ? -32768L : v));
    }
}

uint8_t tf_accel_cal_level(tf_accel_cal *c, const int32_t sum[3], uint16_t n)
{
    int32_t mean[3], off[3];
    uint8_t i;
    if (n == 0)
        return TF_CAL_BAD_COUNT;
    for (i = 0; i < 3; i++)
        mean[i] = div_round(sum[i], (int32_t)n);
    /* offset so that (mean - offset) * scale reads (0, 0, 1 g) */
    off[0] = mean[0];
    off[1] = mean[1];
    off[2] = mean[2] - div_round(CAL_ONE_G * 16384L, c->scale_q14[2] > 0 ? c->scale_q14[2] : 16384);
    if (mean[2] < CAL_POSE_MIN)
        return TF_CAL_NOT_LEVEL;
    for (i = 0; i < 3; i++)
        if (abs32(off[i]) > TF_CAL_MAX_OFFSET)
            return TF_CAL_BAD_RANGE;
    for (i = 0; i < 3; i++)
        c->offset[i] = (int16_t)off[i];
    if (c->scale_q14[0] <= 0 || c->scale_q14[1] <= 0 || c->scale_q14[2] <= 0)
        c->scale_q14[0] = c->scale_q14[1] = c->scale_q14[2] = 16384;
    c->valid = 1;
    return TF_CAL_OK;
}

uint8_t tf_accel_cal_six(tf_accel_cal *c, const int32_t sum[6][3], const uint16_t n[6])
{
    int32_t mean[6][3], off[3], scale[3];
    uint8_t p, i;
    for (p = 0; p < 6; p++) {
        if (n[p] == 0)
            return TF_CAL_BAD_COUNT;
        for (i = 0; i < 3; i++)
            mean[p][i] = div_round(sum[p][i], (int32_t)n[p]);
    }
    /* pose 2i has axis i up (reads +1 g), pose 2i+1 has it down (-1 g); the others level */
    for (p = 0; p < 6; p++) {
        uint8_t axis = (uint8_t)(p / 2);
        int32_t up = (p % 2 == 0) ? mean[p][axis] : -mean[p][axis];
        if (up < CAL_POSE_MIN)
            return TF_CAL_NOT_LEVEL;
        for (i = 0; i < 3; i++)
            if (i != axis && abs32(mean[p][i]) > CAL_POSE_MAX_OTHER)
                return TF_CAL_NOT_LEVEL;
    }
    for (i = 0; i < 3; i++) {
        int32_t plus = mean[2 * i][i], minus = mean[2 * i + 1][i];
        off[i] = div_round(plus + minus, 2);
        scale[i] = div_round(2L * CAL_ONE_G * 16384L, plus - minus); /* 2 g over the span, Q14 */
        if (abs32(off[i]) > TF_CAL_MAX_OFFSET || scale[i] < TF_CAL_SCALE_MIN_Q14 ||
            scale[i] > TF_CAL_SCALE_MAX_Q14)
            return TF_CAL_BAD_RANGE;
    }
    for (i = 0; i < 3; i++) {
        c->offset[i] = (int16_t)off[i];
        c->scale_q14[i] = (int16_t)scale[i];
    }
    c->valid = 1;
    return TF_CAL_OK;
}
