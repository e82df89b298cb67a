/*
 * Tilt filter (see tilt_filter.h). Fixed-point formats used below:
 *   Qn      value * 2^n in an int32
 *   g_q30   gravity unit vector, Q30
 *   theta   rotation angle of one step, rad in Q32 (at most 0.15 rad per step in use)
 *   d_q8    bias-corrected gyro rate, counts in Q8
 * mulh(a, b) = (a * b) >> 32 is the only multiplication in the hot path: on AVR it is one
 * 32x32->64 multiply whose high word is kept (no 64-bit shift or division).
 */
#include "tilt_filter.h"

/* Gains (rad/s, and rad/s^2 for the integral), in Q16. */
#define TF_KP_Q16 32768L         /* 0.5 rad/s: accelerometer pull, time constant 2 s */
#define TF_KP_FAST_Q16 327680L   /* 5 rad/s: during start-up learning and recovery */
#define TF_KI_Q16 328L           /* 0.005 rad/s^2: slow bias correction while moving */
#define TF_FAST_TIME_DIV 2u      /* fast gain for 1/2 s after an (re)initialisation */

#define TF_LEARN_TIME_S 2u       /* start-up gyro average, s */
#define TF_RECOVERY_TIME_S 2u    /* continuous rejection before the direction gate opens, s */
#define TF_STILL_TIME_S 1u       /* still this long before the bias tracker runs, s */
#define TF_STILL_TAU_S 8u        /* bias tracker time constant, s (Fusion: 0.02 Hz) */

/* |a|^2 window for accepting the accelerometer: |a| within 0.9 .. 1.1 g. */
#define TF_ONE_G_SQ (1UL << 26) /* 8192^2 counts^2 */
#define TF_MAG_SQ_LO (TF_ONE_G_SQ / 100UL * 81UL)
#define TF_MAG_SQ_HI (TF_ONE_G_SQ / 100UL * 121UL)
/* Direction gate: cos(10 deg) in Q28; a recovery ends once within 1 deg: cos(1 deg) in Q28. */
#define TF_COS_GATE_Q28 264357318L
#define TF_COS_RECOVERED_Q28 268394572L
/* Start-up learning restarts when a rate departs from the running mean by 3 deg/s (counts). */
#define TF_LEARN_MOTION_COUNTS 197L
/* Still: every bias-corrected rate under 2 deg/s (counts in Q8). */
#define TF_STILL_Q8 (131L << 8)
/* Bias clamp: +-4096 counts (62.5 deg/s) in Q16; keeps the theta arithmetic in range. */
#define TF_BIAS_MAX_Q16 (4096L << 16)
/* dt * pi / 180 / 65.5 * 2^49 divided by the rate gives rad_per_count (see tf_set_rate). */
#define TF_RAD_PER_COUNT_Q49 150005041392LL /* 2^49 * pi / (180 * 65.5) */
/* Gyro counts per rad/s (65.5 * 180 / pi), Q8, for the integral gain. */
#define TF_COUNTS_PER_RAD_Q8 960736L

#define TF_Q30_ONE 1073741824L
#define TF_Q30_THREE_HALVES 1610612736L

/* High word of the 64-bit product, i.e. floor(a * b / 2^32). On little-endian targets it is read
 * from the product's upper half: avr-gcc 5 would otherwise call a bit-by-bit 64-bit shift. */
static int32_t mulh(int32_t a, int32_t b)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    union {
        int64_t product;
        int32_t word[2];
    } u;
    u.product = (int64_t)a * (int64_t)b;
    return u.word[1];
#else
    return (int32_t)(((int64_t)a * (int64_t)b) >> 32);
#endif
}

static int32_t clamp32(int32_t v, int32_t lo, int32_t hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static uint32_t isqrt64(uint64_t v)
{
    uint64_t bit = (uint64_t)1 << 62, r = 0;
    while (bit > v)
        bit >>= 2;
    while (bit != 0) {
        if (v >= r + bit) {
            v -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    return (uint32_t)r;
}

/* Exact start from one accelerometer sample: g = -a / |a| (init / reset only: 64-bit division). */
static void init_from_accel(tf_filter *f, const int16_t a[3], uint32_t mag_sq)
{
    uint32_t norm_q16 = isqrt64((uint64_t)mag_sq << 32); /* |a| counts, Q16 */
    uint8_t i;
    for (i = 0; i < 3; i++)
        f->g_q30[i] = (int32_t)(-((int64_t)a[i] * ((int64_t)1 << 46)) / (int64_t)norm_q16);
    f->initialised = 1;
    f->fast_n = (uint16_t)(f->rate_hz / TF_FAST_TIME_DIV);
    f->reject_n = 0;
}

void tf_set_rate(tf_filter *f, uint16_t rate_hz)
{
    if (rate_hz < TF_RATE_MIN_HZ)
        rate_hz = TF_RATE_MIN_HZ;
    if (rate_hz > TF_RATE_MAX_HZ)
        rate_hz = TF_RATE_MAX_HZ;
    f->rate_hz = rate_hz;
    /* theta_q32 = mulh(d_q8 << 7, rad_per_count): (d * 2^15 * c * 2^17) >> 32 = d * c. */
    f->rad_per_count = (int32_t)((TF_RAD_PER_COUNT_Q49 + rate_hz / 2) / rate_hz);
    /* theta_q32 = mulh(e_q30, k_dt) with k_dt = K * dt * 2^34. */
    f->kp_dt = (int32_t)((((int64_t)TF_KP_Q16) << 18) / rate_hz);
    f->kp_fast_dt = (int32_t)((((int64_t)TF_KP_FAST_Q16) << 18) / rate_hz);
    /* bias_q16 -= mulh(e_q30, ki_dt) with ki_dt = Ki * dt * counts_per_rad * 2^18. */
    f->ki_dt = (int32_t)(((int64_t)TF_KI_Q16 * TF_COUNTS_PER_RAD_Q8 / rate_hz) >> 6);
    f->still_alpha_q16 = (int32_t)((65536L + (int32_t)(TF_STILL_TAU_S * rate_hz) / 2) /
                                   (int32_t)(TF_STILL_TAU_S * rate_hz));
    f->learn_target = (uint16_t)(TF_LEARN_TIME_S * rate_hz);
}

void tf_init(tf_filter *f, uint16_t rate_hz)
{
    uint8_t i;
    for (i = 0; i < 3; i++) {
        f->g_q30[i] = 0;
        f->bias_q16[i] = 0;
        f->learn_sum[i] = 0;
        f->gyro_prev[i] = 0;
    }
    f->g_q30[2] = -TF_Q30_ONE;
    f->learn_n = 0;
    f->still_n = 0;
    f->reject_n = 0;
    f->fast_n = 0;
    f->initialised = 0;
    f->have_prev = 0;
    f->learning = 1;
    f->recovering = 1;
    f->flags = TF_FLAG_GYRO_BIAS_LEARNING | TF_FLAG_RECOVERING;
    tf_set_rate(f, rate_hz);
}

void tf_reset(tf_filter *f)
{
    f->initialised = 0;
    f->have_prev = 0;
    f->still_n = 0;
    f->reject_n = 0;
    f->recovering = 1;
    if (f->learning) {
        f->learn_n = 0;
        f->learn_sum[0] = f->learn_sum[1] = f->learn_sum[2] = 0;
    }
    f->flags |= TF_FLAG_RECOVERING;
}

void tf_set_gyro_bias(tf_filter *f, const int16_t bias_counts[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++)
        f->bias_q16[i] = clamp32((int32_t)bias_counts[i] * 65536L, -TF_BIAS_MAX_Q16, TF_BIAS_MAX_Q16);
    f->learning = 0;
    f->still_n = 0;
}

/* Start-up gyro bias: running mean of the samples since the board was last seen moving. */
static void learn_bias(tf_filter *f, const int16_t gyro[3])
{
    uint8_t i;
    int32_t n = f->learn_n;
    for (i = 0; i < 3; i++) {
        int32_t dev = (int32_t)gyro[i] * n - f->learn_sum[i];
        if (n > 0 && (dev > TF_LEARN_MOTION_COUNTS * n || dev < -TF_LEARN_MOTION_COUNTS * n)) {
            f->learn_n = 0; /* moved: start the average again */
            f->learn_sum[0] = f->learn_sum[1] = f->learn_sum[2] = 0;
            n = 0;
            break;
        }
    }
    n++;
    for (i = 0; i < 3; i++) {
        int32_t sum = f->learn_sum[i] + gyro[i];
        int32_t q = sum / n, r = sum % n; /* 32-bit divisions: start-up only */
        f->learn_sum[i] = sum;
        f->bias_q16[i] = clamp32(q * 65536L + (r * 65536L) / n, -TF_BIAS_MAX_Q16, TF_BIAS_MAX_Q16);
    }
    f->learn_n = (uint16_t)n;
    if (f->learn_n >= f->learn_target)
        f->learning = 0;
}

/* Unit accelerometer direction a/|a| in Q30 for |a| within the acceptance window (Newton, 2 steps). */
static void accel_unit(const int16_t a[3], uint32_t mag_sq, int32_t out[3])
{
    int32_t y = TF_Q30_THREE_HALVES - (int32_t)(mag_sq << 3); /* 1.5 - r/2, r = |a|^2 / g^2 */
    int32_t y2 = mulh(y, y) << 2;
    int32_t ry2 = mulh((int32_t)(mag_sq << 4), y2) << 2;
    uint8_t i;
    y = mulh(y, TF_Q30_THREE_HALVES - (ry2 >> 1)) << 2; /* 1/|a| in 1/g, Q30 */
    for (i = 0; i < 3; i++)
        out[i] = mulh((int32_t)a[i] * 65536L, y) << 3;
}

void tf_update(tf_filter *f, const int16_t accel[3], const int16_t gyro[3])
{
    int32_t theta[3], d_q8[3], g[3];
    uint32_t mag_sq = (uint32_t)((int32_t)accel[0] * accel[0]) + (uint32_t)((int32_t)accel[1] * accel[1]) +
                      (uint32_t)((int32_t)accel[2] * accel[2]);
    uint8_t mag_ok = mag_sq >= TF_MAG_SQ_LO && mag_sq <= TF_MAG_SQ_HI;
    uint8_t flags = 0, still = mag_ok, i;
    int32_t n2, inv;

    if (!f->initialised) {
        if (mag_sq != 0 && (mag_ok || f->reject_n >= f->rate_hz / 2u)) {
            init_from_accel(f, accel, mag_sq);
        } else {
            if (f->reject_n < 0xFFFFu)
                f->reject_n++;
            f->flags = (uint8_t)(TF_FLAG_ACCEL_REJECTED | TF_FLAG_RECOVERING |
                                 (f->learning ? TF_FLAG_GYRO_BIAS_LEARNING : 0));
            return;
        }
    }
    if (f->learning)
        learn_bias(f, gyro);
    if (!f->have_prev) {
        for (i = 0; i < 3; i++)
            f->gyro_prev[i] = gyro[i];
        f->have_prev = 1;
    }

    /* Gyro: trapezoid of this and the previous sample, bias removed; angle of this step. */
    for (i = 0; i < 3; i++) {
        int32_t b_q8 = (f->bias_q16[i] + 128) >> 8;
        int32_t avg_q8 = (((int32_t)gyro[i] + f->gyro_prev[i]) << 7) - b_q8;
        d_q8[i] = ((int32_t)gyro[i] << 8) - b_q8;
        theta[i] = mulh(avg_q8 << 7, f->rad_per_count);
        if (d_q8[i] > TF_STILL_Q8 || d_q8[i] < -TF_STILL_Q8)
            still = 0;
        f->gyro_prev[i] = gyro[i];
        if (gyro[i] == 32767 || gyro[i] == -32768)
            f->reject_n = 0xFFFFu; /* rotation lost at the range end: reopen the gate */
    }
    for (i = 0; i < 3; i++)
        g[i] = f->g_q30[i];

    /* Accelerometer: pull toward m = -a/|a| unless |a| is off 1 g or m disagrees (gated). */
    if (mag_ok) {
        int32_t m[3], e[3], dot;
        uint8_t gate_open = f->recovering || f->reject_n >= (uint16_t)(TF_RECOVERY_TIME_S * f->rate_hz);
        accel_unit(accel, mag_sq, m);
        for (i = 0; i < 3; i++)
            m[i] = -m[i];
        dot = mulh(m[0], g[0]) + mulh(m[1], g[1]) + mulh(m[2], g[2]);
        if (dot >= TF_COS_GATE_Q28 || gate_open) {
            int32_t k = (f->learning || f->fast_n > 0 || gate_open) ? f->kp_fast_dt : f->kp_dt;
            e[0] = (mulh(m[1], g[2]) - mulh(m[2], g[1])) << 2; /* m x g, Q30 */
            e[1] = (mulh(m[2], g[0]) - mulh(m[0], g[2])) << 2;
            e[2] = (mulh(m[0], g[1]) - mulh(m[1], g[0])) << 2;
            for (i = 0; i < 3; i++) {
                theta[i] += mulh(e[i], k);
                if (!f->learning)
                    f->bias_q16[i] = clamp32(f->bias_q16[i] - mulh(e[i], f->ki_dt), -TF_BIAS_MAX_Q16,
                                             TF_BIAS_MAX_Q16);
            }
            f->recovering = gate_open && dot < TF_COS_RECOVERED_Q28; /* open until it agrees */
            f->reject_n = 0;
        } else {
            flags |= TF_FLAG_ACCEL_REJECTED;
        }
    } else {
        flags |= TF_FLAG_ACCEL_REJECTED;
    }
    if (flags & TF_FLAG_ACCEL_REJECTED) {
        if (f->reject_n < 0xFFFFu)
            f->reject_n++;
    }
    if (f->fast_n > 0)
        f->fast_n--;

    /* Still board after the start-up: track the bias slowly toward the measured rate. */
    if (f->learning) {
        f->still_n = 0;
    } else if (still) {
        if (f->still_n < 0xFFFFu)
            f->still_n++;
        if (f->still_n >= (uint16_t)(TF_STILL_TIME_S * f->rate_hz)) {
            flags |= TF_FLAG_STILL;
            for (i = 0; i < 3; i++)
                f->bias_q16[i] += (d_q8[i] * f->still_alpha_q16) >> 8;
        }
    } else {
        f->still_n = 0;
    }

    /* Rotate: dg/dt = g x w. Rodrigues to third order in the step angle theta:
     * g' = g + (1 - |theta|^2 / 6) (g x theta) + (g x theta) x theta / 2, then renormalise. */
    {
        int32_t c[3], t2, s_q30;
        c[0] = mulh(g[1], theta[2]) - mulh(g[2], theta[1]);
        c[1] = mulh(g[2], theta[0]) - mulh(g[0], theta[2]);
        c[2] = mulh(g[0], theta[1]) - mulh(g[1], theta[0]);
        t2 = mulh(theta[0], theta[0]) + mulh(theta[1], theta[1]) + mulh(theta[2], theta[2]); /* Q32 */
        s_q30 = TF_Q30_ONE - mulh(t2, 178956971L); /* 1 - |theta|^2 / 6: 178956971 = 2^32 / 24 */
        f->g_q30[0] = g[0] + (mulh(c[0], s_q30) << 2) + ((mulh(c[1], theta[2]) - mulh(c[2], theta[1])) >> 1);
        f->g_q30[1] = g[1] + (mulh(c[1], s_q30) << 2) + ((mulh(c[2], theta[0]) - mulh(c[0], theta[2])) >> 1);
        f->g_q30[2] = g[2] + (mulh(c[2], s_q30) << 2) + ((mulh(c[0], theta[1]) - mulh(c[1], theta[0])) >> 1);
    }
    n2 = mulh(f->g_q30[0], f->g_q30[0]) + mulh(f->g_q30[1], f->g_q30[1]) + mulh(f->g_q30[2], f->g_q30[2]);
    inv = TF_Q30_THREE_HALVES - (n2 << 1); /* 1.5 - |g|^2 / 2, Q30 */
    for (i = 0; i < 3; i++)
        f->g_q30[i] = mulh(f->g_q30[i], inv) << 2;

    if (f->learning)
        flags |= TF_FLAG_GYRO_BIAS_LEARNING;
    if (f->recovering || f->fast_n > 0)
        flags |= TF_FLAG_RECOVERING;
    f->flags = flags;
}

void tf_gravity_q14(const tf_filter *f, int16_t out[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++)
        out[i] = (int16_t)clamp32((f->g_q30[i] + 32768L) >> 16, -16384L, 16384L);
}

void tf_gravity_q30(const tf_filter *f, int32_t out[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++)
        out[i] = f->g_q30[i];
}

uint8_t tf_flags(const tf_filter *f)
{
    return f->flags;
}

void tf_gyro_bias_q16(const tf_filter *f, int32_t out[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++)
        out[i] = f->bias_q16[i];
}

uint16_t tf_filter_size(void)
{
    return (uint16_t)sizeof(tf_filter);
}
