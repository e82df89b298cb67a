/*
 * Tilt filter (see tilt_filter.h).
 *
 * Fixed-point formats (Qn: value * 2^n):
 *   g_q30      gravity unit vector, int32 Q30: the state, kept at full precision
 *   g14        the state rounded to int16 Q14, the operand of every product with it
 *   theta      rotation angle of one step, rad, int32 Q32 (|theta| < 0.25 rad per step)
 *   bias_step  gyro bias as the angle it adds per step, rad Q32: the trapezoid of two samples
 *              is half_prev + half - bias_step, with half = gyro * dt/2 in rad Q32
 *   m15, e13   accelerometer direction (int16 Q15) and error axis m x g (int16 Q13)
 * Every product has 16-bit operands (a 32-bit operand is split into its two 16-bit halves), so
 * the ATmega328P runs them on its hardware multiplier through libgcc's 16x16->32 helpers; taking
 * the high half of a 32-bit value is a byte move, not a shift loop. 64-bit arithmetic appears
 * only in tf_set_rate and the bias accessors.
 */
#include "tilt_filter.h"

/* Gains: Kp pulls toward the accelerometer (rad/s), Ki corrects the gyro bias (rad/s^2). */
#define TF_KP_X_2P19 262144L        /* Kp = 0.5 rad/s (time constant 2 s), times 2^19 */
#define TF_KP_FAST_X_2P19 2621440L  /* 5 rad/s during start-up learning and recovery */
#define TF_KI_X_2P35 171798692LL    /* Ki = 0.005 rad/s^2, times 2^35 */
#define TF_FAST_TIME_DIV 2u         /* fast gain for 1/2 s after an (re)initialisation */

#define TF_LEARN_TIME_S 2u          /* still stretch that ends the start-up learning, s */
#define TF_SNAP_DIV 8u              /* a still stretch of 1/8 s (rounded up to 2^k samples) is used */
#define TF_RECOVERY_TIME_S 2u       /* continuous rejection before the direction gate opens, s */
#define TF_STILL_TIME_S 1u          /* still this long before the bias tracker runs, s */
#define TF_STILL_TAU_S 8u           /* bias tracker time constant, s (Fusion: 0.02 Hz) */

/* |a|^2 window for accepting the accelerometer: |a| within 0.9 .. 1.1 g. */
#define TF_ONE_G_SQ (1UL << 26) /* 8192^2 counts^2 */
#define TF_MAG_SQ_LO (TF_ONE_G_SQ / 100UL * 81UL)
#define TF_MAG_SQ_HI (TF_ONE_G_SQ / 100UL * 121UL)
/* Direction gate: cos(10 deg) in Q29. A recovery ends once within 0.5 deg: |m x g|^2 below
 * sin^2(0.5 deg) with m x g in Q13 (the cross product resolves small angles, the dot does not). */
#define TF_COS_GATE_Q29 528714636L
#define TF_SIN2_RECOVERED_Q26 5111L
/* A still stretch (start-up) ends when a rate departs from the stretch's running mean by 3 deg/s
 * or an accelerometer axis by 0.03 g (counts), or |a| leaves 0.9 .. 1.1 g. */
#define TF_LEARN_MOTION_COUNTS 197
#define TF_LEARN_ACCEL_COUNTS 246
/* After the start-up: a board still for TF_STILL_TIME_S whose estimate is more than 2 deg off the
 * accelerometer re-converges with the fast gain (sin^2(2 deg) with m x g in Q13). */
#define TF_SIN2_DISAGREE_Q26 81737L
#define TF_DISAGREE_TIME_DIV 4u     /* ... for 1/4 s */
/* Renormalisation: a second Newton step when |1 - |g|^2| exceeds 2^-11 (Q28). */
#define TF_NEWTON_AGAIN_Q28 131072L
/* Still: every bias-corrected rate within 127 counts (1.94 deg/s). */
#define TF_STILL_COUNTS 127L
/* Bias clamp: +-4096 counts (62.5 deg/s); keeps the theta arithmetic in range. */
#define TF_BIAS_MAX_COUNTS 4096L
/* Half-step angle per gyro count at 1 Hz, rad Q32 * 2^16: 2^47 * pi / (180 * 65.5). */
#define TF_HALF_STEP_PER_COUNT_HZ 37501260348LL

#define TF_Q30_ONE 1073741824L
#define TF_Q27_UNDER_ONE (134217728L - 4096L) /* just under 1.0 in Q27, so Q15 stays in int16 */

/* The two 16-bit halves of an int32 (little-endian layout unless the compiler says otherwise). */
typedef union tf_split {
    int32_t w;
    struct {
#if defined(__BYTE_ORDER__) && defined(__ORDER_BIG_ENDIAN__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
        int16_t hi;
        uint16_t lo;
#else
        uint16_t lo;
        int16_t hi;
#endif
    } h;
} tf_split;

/* floor(v / 2^16) */
static int16_t hi16(int32_t v)
{
    tf_split s;
    s.w = v;
    return s.h.hi;
}

/* v mod 2^16 */
static uint16_t lo16(int32_t v)
{
    tf_split s;
    s.w = v;
    return s.h.lo;
}

/* round(v / 2^16) */
static int16_t round16(int32_t v)
{
    return hi16(v + 32768L);
}

/* 16x16 -> 32 products (typed so that avr-gcc uses its widening multiply helpers). */
static int32_t mul_ss(int16_t a, int16_t b)
{
    return (int32_t)a * b;
}

static int32_t mul_su(int16_t a, uint16_t b)
{
    return (int32_t)a * (int32_t)b;
}

static uint32_t mul_uu(uint16_t a, uint16_t b)
{
    return (uint32_t)a * b;
}

/* floor(a * x / 2^16) for int32 a and int16 x: two partial products, exact. */
static int32_t mul_l16(int32_t a, int16_t x)
{
    return mul_ss(hi16(a), x) + hi16(mul_su(x, lo16(a)));
}

/* floor(a * b / 2^32) for int32 a and b: four partial products, exact. */
static int32_t mulh32(int32_t a, int32_t b)
{
    int16_t ah = hi16(a), bh = hi16(b);
    uint16_t al = lo16(a), bl = lo16(b);
    int32_t mid = mul_su(ah, bl) + (int32_t)(mul_uu(al, bl) >> 16);
    int32_t mid2 = mul_su(bh, al) + lo16(mid);
    return mul_ss(ah, bh) + hi16(mid) + hi16(mid2);
}

static int32_t clamp32(int32_t v, int32_t lo, int32_t hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static uint16_t isqrt32(uint32_t v)
{
    uint32_t bit = 1UL << 30, r = 0;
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
    return (uint16_t)r;
}

/* Start from an accelerometer reading: g = -a / |a|, then the running mean of the directions with
 * weight 1/n from n = avg_n on (init, reset and a still stretch only: 32-bit divisions). */
static void init_from_accel(tf_filter *f, const int16_t a[3], uint32_t mag_sq, uint16_t avg_n)
{
    int32_t norm = isqrt32(mag_sq); /* |a| in counts, > 0 */
    uint8_t i;
    for (i = 0; i < 3; i++) {
        int32_t num = -((int32_t)a[i] * 32768L); /* a / |a| in Q15 plus a remainder */
        int32_t q = num / norm, r = num % norm;
        f->g_q30[i] = q * 32768L + (r * 32768L) / norm;
    }
    f->initialised = 1;
    f->avg_n = avg_n;
    f->fast_n = (uint16_t)(f->rate_hz / TF_FAST_TIME_DIV);
    f->reject_n = 0;
}

/* Gyro bias in counts Q16 -> angle per step, rad Q32. */
static int32_t bias_to_step(const tf_filter *f, int32_t bias_q16)
{
    return mulh32(bias_q16, 2 * f->half_c);
}

/* bias_step[i] += whole + fraction / 2^16 (|fraction| < 2^30). The fraction's remainder is
 * carried to the next step, so updates far below one unit of bias_step add up instead of being
 * rounded away (at 1000 Hz a step of the integral term is a few hundredths of a unit). */
static void bias_add(tf_filter *f, uint8_t i, int32_t whole, int32_t fraction)
{
    int32_t acc = fraction + f->bias_frac[i];
    f->bias_frac[i] = lo16(acc);
    f->bias_step[i] = clamp32(f->bias_step[i] + whole + hi16(acc), -f->bias_max, f->bias_max);
}

/* |g| back to 1: g += g (1 - |g|^2) / 2, one Newton step (the same factor on every component, so
 * the direction is kept). |g|^2 comes from the full Q30 state (g = h 2^16 + l with h = hi16(g):
 * g^2 / 2^32 = h^2 + 2 h l / 2^16, the l^2 / 2^32 < 1 left out) and the factor is applied in Q32,
 * so that |g| ends within 10^-7 of 1 and the Q14 output within its rounding (at most sqrt(3)/2
 * LSB) of 16384. Returns 1 - |g|^2 before the step, Q28. */
static int32_t renormalise(tf_filter *f)
{
    int32_t n2 = 0, eps, d;
    int16_t dh;
    uint16_t dl;
    uint8_t i;
    for (i = 0; i < 3; i++) {
        int16_t h = hi16(f->g_q30[i]);
        n2 += mul_ss(h, h) + 2 * (int32_t)hi16(mul_su(h, lo16(f->g_q30[i]))); /* Q28 */
    }
    eps = clamp32(TF_Q30_ONE / 4 - n2, -(1L << 27), 1L << 27);
    d = eps << 3; /* (1 - |g|^2) / 2 in Q32, as its two halves */
    dh = hi16(d);
    dl = lo16(d);
    for (i = 0; i < 3; i++) {
        int32_t g = f->g_q30[i];
        f->g_q30[i] = g + mul_l16(g, dh) + hi16(mul_su(hi16(g), dl));
    }
    return eps;
}

void tf_set_rate(tf_filter *f, uint16_t rate_hz)
{
    uint16_t old_rate = f->rate_hz;
    uint8_t i;
    if (rate_hz < TF_RATE_MIN_HZ)
        rate_hz = TF_RATE_MIN_HZ;
    if (rate_hz > TF_RATE_MAX_HZ)
        rate_hz = TF_RATE_MAX_HZ;
    f->rate_hz = rate_hz;
    f->half_c = (int32_t)((TF_HALF_STEP_PER_COUNT_HZ + rate_hz / 2) / rate_hz);
    f->bias_max = mul_l16(2 * f->half_c, (int16_t)TF_BIAS_MAX_COUNTS);
    f->still_max = mul_l16(2 * f->half_c, (int16_t)TF_STILL_COUNTS);
    /* theta_q32 += e13 * kp13 */
    f->kp13 = (int16_t)((TF_KP_X_2P19 + rate_hz / 2) / rate_hz);
    f->kp_fast13 = (int16_t)((TF_KP_FAST_X_2P19 + rate_hz / 2) / rate_hz);
    /* bias_step -= (e13 * ki13) / 2^16, the fraction carried (bias_add) */
    f->ki13 = (int16_t)((TF_KI_X_2P35 + (int64_t)rate_hz * rate_hz / 2) / ((int64_t)rate_hz * rate_hz));
    f->still_alpha16 = (int16_t)((65536L + (int32_t)(TF_STILL_TAU_S * rate_hz) / 2) /
                                 (int32_t)(TF_STILL_TAU_S * rate_hz));
    f->learn_target = (uint16_t)(TF_LEARN_TIME_S * rate_hz);
    for (f->learn_snap = 1; f->learn_snap < rate_hz / TF_SNAP_DIV; f->learn_snap <<= 1)
        ;
    /* the bias in rad/s stays: its angle per step scales with the step */
    if (old_rate >= TF_RATE_MIN_HZ && old_rate != rate_hz)
        for (i = 0; i < 3; i++)
            f->bias_step[i] = (int32_t)((int64_t)f->bias_step[i] * old_rate / rate_hz);
    f->have_prev = 0;
}

void tf_init(tf_filter *f, uint16_t rate_hz)
{
    uint8_t i;
    for (i = 0; i < 3; i++) {
        f->g_q30[i] = 0;
        f->bias_step[i] = 0;
        f->bias_frac[i] = 0;
        f->half_prev[i] = 0;
        f->learn_sum[i] = 0;
        f->learn_acc[i] = 0;
    }
    f->g_q30[2] = -TF_Q30_ONE;
    f->rate_hz = 0;
    f->learn_n = 0;
    f->still_n = 0;
    f->reject_n = 0;
    f->disagree_n = 0;
    f->fast_n = 0;
    f->avg_n = 0;
    f->initialised = 0;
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
    f->learn_n = 0;
    f->flags |= TF_FLAG_RECOVERING;
}

void tf_reconverge(tf_filter *f)
{
    f->fast_n = (uint16_t)(f->rate_hz / TF_FAST_TIME_DIV);
}

void tf_set_gyro_bias(tf_filter *f, const int16_t bias_counts[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++)
        f->bias_step[i] = mul_l16(2 * f->half_c, (int16_t)clamp32(bias_counts[i], -TF_BIAS_MAX_COUNTS,
                                                                   TF_BIAS_MAX_COUNTS));
    f->learning = 0;
    f->still_n = 0;
}

/* Start-up: the gyro bias from still stretches only. A stretch is the run of samples since the
 * board was last seen moving (a rate off the stretch's running mean by 3 deg/s, an accelerometer
 * axis off its mean by 0.03 g, or |a| off 1 g). From learn_snap samples (1/8 s) on, its gyro mean
 * is the bias in use (refreshed at 2^k samples: a shift) and the estimate restarts from its mean
 * accelerometer direction; a stretch of 2 s (one division) ends the learning. A stretch that
 * breaks earlier leaves the bias of its last refresh. */
static void learn_bias(tf_filter *f, const int16_t gyro[3], const int16_t accel[3], uint8_t mag_ok)
{
    uint8_t i, k;
    uint16_t n = f->learn_n;
    int32_t limit = mul_su(TF_LEARN_MOTION_COUNTS, n), limit_a = mul_su(TF_LEARN_ACCEL_COUNTS, n);
    if (!mag_ok) {
        f->learn_n = 0;
        return;
    }
    for (i = 0; i < 3 && n > 0; i++) {
        int32_t dev = mul_su(gyro[i], n) - f->learn_sum[i];
        int32_t dev_a = mul_su(accel[i], n) - f->learn_acc[i];
        if (dev > limit || dev < -limit || dev_a > limit_a || dev_a < -limit_a)
            n = 0; /* moved: this sample starts a new stretch */
    }
    if (n == 0)
        for (i = 0; i < 3; i++)
            f->learn_sum[i] = f->learn_acc[i] = 0;
    n++;
    for (i = 0; i < 3; i++) {
        f->learn_sum[i] += gyro[i];
        f->learn_acc[i] += accel[i];
    }
    f->learn_n = n;
    if (n >= f->learn_target) {
        for (i = 0; i < 3; i++) {
            int32_t q = clamp32(f->learn_sum[i] / n, -TF_BIAS_MAX_COUNTS, TF_BIAS_MAX_COUNTS);
            int32_t r = f->learn_sum[i] % n;
            f->bias_step[i] = bias_to_step(f, q * 65536L + (r * 65536L) / n);
        }
        f->learning = 0;
    } else if (n >= f->learn_snap && (n & (n - 1u)) == 0) {
        int16_t mean_a[3];
        uint32_t mag_sq = 0;
        for (k = 0; (1u << k) < n; k++)
            ;
        for (i = 0; i < 3; i++) { /* mean * 2^16 = sum * 2^(16 - k), in two exact halves */
            int32_t q = clamp32(f->learn_sum[i] >> k, -TF_BIAS_MAX_COUNTS, TF_BIAS_MAX_COUNTS);
            f->bias_step[i] = bias_to_step(f, q * 65536L + (int32_t)(((uint32_t)f->learn_sum[i] << (16 - k)) & 0xFFFFu));
            mean_a[i] = (int16_t)(f->learn_acc[i] >> k);
            mag_sq += (uint32_t)mul_ss(mean_a[i], mean_a[i]);
        }
        if (n == f->learn_snap) /* still and not accelerating: the mean direction is the tilt */
            init_from_accel(f, mean_a, mag_sq, n);
    }
}

void tf_update(tf_filter *f, const int16_t accel[3], const int16_t gyro[3])
{
    int32_t theta[3], half[3], c[3];
    int16_t g14[3], t16[3], c16[3];
    uint32_t mag_sq = (uint32_t)mul_ss(accel[0], accel[0]) + (uint32_t)mul_ss(accel[1], accel[1]) +
                      (uint32_t)mul_ss(accel[2], accel[2]);
    uint8_t mag_ok = mag_sq >= TF_MAG_SQ_LO && mag_sq <= TF_MAG_SQ_HI;
    uint8_t flags = 0, still = mag_ok, saturated = 0, i;

    if (!f->initialised) {
        if (mag_sq != 0 && (mag_ok || f->reject_n >= f->rate_hz / 2u)) {
            init_from_accel(f, accel, mag_sq, 1);
        } else {
            if (f->reject_n < 0xFFFFu)
                f->reject_n++;
            f->flags = (uint8_t)(TF_FLAG_ACCEL_REJECTED | TF_FLAG_RECOVERING |
                                 (f->learning ? TF_FLAG_GYRO_BIAS_LEARNING : 0));
            return;
        }
    }
    if (f->learning)
        learn_bias(f, gyro, accel, mag_ok);

    /* Gyro: trapezoid of this and the previous sample, bias removed: the angle of this step. */
    for (i = 0; i < 3; i++) {
        half[i] = mul_l16(f->half_c, gyro[i]);
        if (!f->have_prev)
            f->half_prev[i] = half[i];
        theta[i] = f->half_prev[i] + half[i] - f->bias_step[i];
        f->half_prev[i] = half[i];
        if (2 * half[i] - f->bias_step[i] > f->still_max || 2 * half[i] - f->bias_step[i] < -f->still_max)
            still = 0;
        if (gyro[i] == 32767 || gyro[i] == -32768)
            saturated = 1;
        g14[i] = round16(f->g_q30[i]);
    }
    f->have_prev = 1;
    if (saturated)
        f->recovering = 1; /* rotation lost at the range end: reopen the gate until it agrees */

    /* Accelerometer: pull toward m = -a/|a| unless |a| is off 1 g or m disagrees (gated). */
    if (mag_ok) {
        int16_t m[3], r_q14 = (int16_t)(mag_sq >> 12), y, y2, ry2;
        int32_t dot;
        uint8_t still_long = f->still_n >= (uint16_t)(TF_STILL_TIME_S * f->rate_hz);
        uint8_t long_rejection = f->reject_n >= (uint16_t)(TF_RECOVERY_TIME_S * f->rate_hz);
        /* 1/|a| in 1/g, Q14: two Newton steps from 1 (|a| within 0.9 .. 1.1 g) */
        y = (int16_t)(24576 - (r_q14 >> 1));
        y2 = hi16(mul_ss(y, y) << 2);
        ry2 = hi16(mul_ss(r_q14, y2) << 2);
        y = hi16(mul_ss(y, (int16_t)(24576 - (ry2 >> 1))) << 2);
        for (i = 0; i < 3; i++) /* counts (Q13) * Q14 = Q27; Q15 = Q27 * 2^4 / 2^16, kept < 1 */
            m[i] = (int16_t)-round16(clamp32(mul_ss(accel[i], y), -TF_Q27_UNDER_ONE, TF_Q27_UNDER_ONE) << 4);
        dot = mul_ss(m[0], g14[0]) + mul_ss(m[1], g14[1]) + mul_ss(m[2], g14[2]); /* Q29 */
        uint8_t disagree = 1;
        if (dot >= TF_COS_GATE_Q29 || f->recovering || long_rejection) {
            int16_t k, e[3], avg_k = 0;
            uint32_t e2;
            uint8_t fast;
            e[0] = round16(mul_ss(m[1], g14[2]) - mul_ss(m[2], g14[1])); /* m x g, Q29 -> Q13 */
            e[1] = round16(mul_ss(m[2], g14[0]) - mul_ss(m[0], g14[2]));
            e[2] = round16(mul_ss(m[0], g14[1]) - mul_ss(m[1], g14[0]));
            e2 = (uint32_t)mul_ss(e[0], e[0]) + (uint32_t)mul_ss(e[1], e[1]) + (uint32_t)mul_ss(e[2], e[2]);
            disagree = dot < 0 || e2 > TF_SIN2_DISAGREE_Q26;
            fast = f->recovering || long_rejection;
            k = (f->learning || f->fast_n > 0 || fast) ? f->kp_fast13 : f->kp13;
            /* right after a start the estimate is the mean of the directions so far (weight 1/n)
             * until 1/n falls to the fast gain's share */
            if (f->avg_n > 0) {
                f->avg_n++;
                avg_k = (int16_t)(32768u / f->avg_n);
                if (mul_ss(avg_k, 16) <= k) {
                    avg_k = 0;
                    f->avg_n = 0;
                }
            }
            for (i = 0; i < 3; i++) {
                theta[i] += avg_k ? clamp32(mul_ss(e[i], avg_k), -134217727L, 134217727L) << 4 : mul_ss(e[i], k);
                if (!f->learning)
                    bias_add(f, i, 0, -mul_ss(e[i], f->ki13));
            }
            /* re-converging until the estimate agrees (sin^2 of the angle, from m x g) */
            f->recovering = saturated || (fast && (dot < 0 || e2 > TF_SIN2_RECOVERED_Q26));
            f->reject_n = 0;
        } else {
            flags |= TF_FLAG_ACCEL_REJECTED;
        }
        /* still for 1 s and over 2 deg off the accelerometer (gated or not) for 1/4 s more, so not
         * the start of a shake, which the gyro does not see: re-converge fast, gate open */
        if (still_long && disagree) {
            if (++f->disagree_n >= f->rate_hz / TF_DISAGREE_TIME_DIV)
                f->recovering = 1;
        } else {
            f->disagree_n = 0;
        }
    } else {
        flags |= TF_FLAG_ACCEL_REJECTED;
        f->disagree_n = 0;
    }
    if ((flags & TF_FLAG_ACCEL_REJECTED) && f->reject_n < 0xFFFFu)
        f->reject_n++;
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
            for (i = 0; i < 3; i++) { /* (rate - bias) * alpha / 2^16, its two halves */
                int32_t d = 2 * half[i] - f->bias_step[i];
                bias_add(f, i, mul_ss(hi16(d), f->still_alpha16), mul_su(f->still_alpha16, lo16(d)));
            }
        }
    } else {
        f->still_n = 0;
    }

    /* Rotate: dg/dt = g x w. Rodrigues to third order in the step angle theta:
     * g' = g + (1 - |theta|^2 / 6) (g x theta) + (g x theta) x theta / 2, then renormalise. */
    {
        uint32_t t2;
        int16_t t6;
        c[0] = mul_l16(theta[2], g14[1]) - mul_l16(theta[1], g14[2]); /* Q32 * Q14 / 2^16 = Q30 */
        c[1] = mul_l16(theta[0], g14[2]) - mul_l16(theta[2], g14[0]);
        c[2] = mul_l16(theta[1], g14[0]) - mul_l16(theta[0], g14[1]);
        for (i = 0; i < 3; i++) {
            t16[i] = round16(theta[i]);            /* Q16 */
            c16[i] = round16(c[i] << 2);           /* Q16 (|c| <= |theta| < 0.25) */
        }
        t2 = (uint32_t)mul_ss(t16[0], t16[0]) + (uint32_t)mul_ss(t16[1], t16[1]) +
             (uint32_t)mul_ss(t16[2], t16[2]);      /* |theta|^2, Q32 */
        t6 = (int16_t)(mul_uu((uint16_t)(t2 >> 16), 10923u) >> 16); /* |theta|^2 / 6, Q16 */
        /* products Q16 * Q16 = Q32; to Q30: / 4 (and / 2 more for the half) */
        f->g_q30[0] += c[0] - (mul_ss(c16[0], t6) >> 2) + ((mul_ss(c16[1], t16[2]) - mul_ss(c16[2], t16[1])) >> 3);
        f->g_q30[1] += c[1] - (mul_ss(c16[1], t6) >> 2) + ((mul_ss(c16[2], t16[0]) - mul_ss(c16[0], t16[2])) >> 3);
        f->g_q30[2] += c[2] - (mul_ss(c16[2], t6) >> 2) + ((mul_ss(c16[0], t16[1]) - mul_ss(c16[1], t16[0])) >> 3);
        {
            int32_t eps = renormalise(f);
            if (eps > TF_NEWTON_AGAIN_Q28 || eps < -TF_NEWTON_AGAIN_Q28)
                renormalise(f); /* after a large step (a start, a snap): once more */
        }
    }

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
    for (i = 0; i < 3; i++) /* counts Q16 = angle per step * 2^16 / (angle per count) */
        out[i] = (int32_t)(((int64_t)f->bias_step[i] << 31) / f->half_c);
}

uint16_t tf_filter_size(void)
{
    return (uint16_t)sizeof(tf_filter);
}
