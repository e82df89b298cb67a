#include "mpu_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <avr_twi.h>
#include <sim_io.h>

#define MPU_ADDR 0x68u
#define REG_GYRO_CONFIG 0x1Bu
#define REG_ACCEL_CONFIG 0x1Cu
#define REG_DATA_FIRST 0x3Bu
#define REG_DATA_LAST 0x48u
#define REG_PWR_MGMT_1 0x6Bu
#define REG_WHO_AM_I 0x75u
#define INTERNAL_RATE_HZ 1000.0 /* the sensor refreshes its data registers at 1 kHz */
#define TEMP_RAW_25C (-3920)    /* (25 - 36.53) * 340 */

static const char TABLE_MAGIC[8] = {'T', 'I', 'L', 'T', 'T', 'A', 'B', '1'};

int mpu_table_load(mpu_table *t, const char *path)
{
    FILE *f = fopen(path, "rb");
    char magic[8];
    uint32_t n, reserved;
    double dt;
    if (!f) {
        perror(path);
        return -1;
    }
    if (fread(magic, 1, 8, f) != 8 || memcmp(magic, TABLE_MAGIC, 8) != 0
        || fread(&n, 4, 1, f) != 1 || fread(&reserved, 4, 1, f) != 1 || fread(&dt, 8, 1, f) != 1
        || n == 0 || !(dt > 0)) {
        fprintf(stderr, "%s: byte 0: not a trajectory table (magic TILTTAB1, n, dt)\n", path);
        fclose(f);
        return -1;
    }
    t->rows = malloc((size_t)n * 6 * sizeof(double));
    if (!t->rows || fread(t->rows, sizeof(double) * 6, n, f) != n) {
        fprintf(stderr, "%s: byte 24: table truncated (expected %u rows of 48 bytes)\n", path, n);
        fclose(f);
        return -1;
    }
    fclose(f);
    t->n = n;
    t->dt_s = dt;
    return 0;
}

/* Truth at t_s, linear between rows, held beyond the ends. */
static void truth_at(const mpu_table *t, double t_s, double out[6])
{
    double x = t_s / t->dt_s, frac;
    uint32_t i;
    int k;
    if (x <= 0) {
        memcpy(out, t->rows, 6 * sizeof(double));
        return;
    }
    if (x >= (double)(t->n - 1)) {
        memcpy(out, t->rows + 6 * (size_t)(t->n - 1), 6 * sizeof(double));
        return;
    }
    i = (uint32_t)x;
    frac = x - i;
    for (k = 0; k < 6; k++)
        out[k] = t->rows[6 * (size_t)i + k] * (1 - frac) + t->rows[6 * (size_t)(i + 1) + k] * frac;
}

static uint64_t splitmix64(uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/* Standard normal deviate, a pure function of (seed, sample index, channel): Box-Muller. */
static double gaussian(uint64_t seed, uint64_t index, unsigned channel)
{
    uint64_t h1 = splitmix64(seed ^ splitmix64(index * 16u + channel));
    uint64_t h2 = splitmix64(h1);
    double u1 = ((double)(h1 >> 11) + 1.0) / 9007199254740993.0; /* (0, 1] */
    double u2 = (double)(h2 >> 11) / 9007199254740992.0;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

static int16_t quantise(double counts)
{
    double r = floor(counts + 0.5);
    if (r > 32767)
        return 32767;
    if (r < -32768)
        return -32768;
    return (int16_t)r;
}

void mpu_model_counts(const mpu_model *m, double t_s, int16_t accel[3], int16_t gyro[3])
{
    uint64_t index = (uint64_t)floor(t_s * INTERNAL_RATE_HZ);
    double t_sample = (double)index / INTERNAL_RATE_HZ, truth[6];
    double accel_lsb = 16384.0 / (double)(1u << ((m->regs[REG_ACCEL_CONFIG] >> 3) & 3u));
    double gyro_lsb = 131.0 / (double)(1u << ((m->regs[REG_GYRO_CONFIG] >> 3) & 3u));
    int k;
    truth_at(&m->table, t_sample, truth);
    for (k = 0; k < 3; k++) {
        double a = truth[k] * (1 + m->err.accel_scale[k]) + m->err.accel_bias_g[k]
                   + m->err.accel_noise_g * gaussian(m->err.seed, index, (unsigned)k);
        double w = truth[3 + k] * (180.0 / M_PI) * (1 + m->err.gyro_scale[k]) + m->err.gyro_bias_dps[k]
                   + m->err.gyro_noise_dps * gaussian(m->err.seed, index, (unsigned)(3 + k));
        accel[k] = quantise(a * accel_lsb);
        gyro[k] = quantise(w * gyro_lsb);
    }
}

static double now_s(const mpu_model *m)
{
    return (double)m->avr->cycle / (double)m->avr->frequency;
}

static void power_on(mpu_model *m)
{
    memset(m->regs, 0, sizeof m->regs);
    m->regs[REG_PWR_MGMT_1] = 0x40; /* the MPU-6050 wakes up asleep */
    m->regs[REG_WHO_AM_I] = m->who_am_i;
    m->reg_ptr = 0;
}

/* On the bus at this time? A sensor coming back is powered up afresh and needs its set-up again. */
static int on_bus(mpu_model *m)
{
    double t = now_s(m);
    int i, present = 1;
    for (i = 0; i < m->n_unplugs; i++)
        if (t >= m->unplug_from[i] && t < m->unplug_to[i])
            present = 0;
    if (present && !m->present)
        power_on(m);
    m->present = (uint8_t)present;
    return present;
}

static void latch_data(mpu_model *m)
{
    int16_t accel[3], gyro[3], values[7];
    int k;
    if (m->regs[REG_PWR_MGMT_1] & 0x40) { /* asleep: no conversions */
        memset(m->latched, 0, sizeof m->latched);
        return;
    }
    mpu_model_counts(m, now_s(m), accel, gyro);
    for (k = 0; k < 3; k++) {
        values[k] = accel[k];
        values[4 + k] = gyro[k];
    }
    values[3] = TEMP_RAW_25C;
    for (k = 0; k < 7; k++) {
        m->latched[2 * k] = (uint8_t)((uint16_t)values[k] >> 8);
        m->latched[2 * k + 1] = (uint8_t)((uint16_t)values[k] & 0xFFu);
    }
}

static uint8_t read_register(mpu_model *m, uint8_t reg)
{
    if (reg >= REG_DATA_FIRST && reg <= REG_DATA_LAST)
        return m->latched[reg - REG_DATA_FIRST];
    return m->regs[reg & 0x7Fu];
}

static void write_register(mpu_model *m, uint8_t reg, uint8_t v)
{
    reg &= 0x7Fu;
    if (reg == REG_WHO_AM_I || (reg >= REG_DATA_FIRST && reg <= REG_DATA_LAST))
        return; /* read-only */
    if (reg == REG_PWR_MGMT_1 && (v & 0x80u)) {
        power_on(m); /* DEVICE_RESET */
        return;
    }
    m->regs[reg] = v;
}

static void reply(mpu_model *m, uint8_t msg, uint8_t data)
{
    avr_raise_irq(m->irq + 1, avr_twi_irq_msg(msg, m->selected, data));
}

static void bus_message(struct avr_irq_t *irq, uint32_t value, void *param)
{
    mpu_model *m = param;
    avr_twi_msg_irq_t v;
    (void)irq;
    v.u.v = value;
    if (v.u.twi.msg & TWI_COND_STOP)
        m->selected = 0;
    if (v.u.twi.msg & TWI_COND_START) {
        m->selected = 0;
        m->bytes_written = 0;
        if ((v.u.twi.addr >> 1) == MPU_ADDR && on_bus(m)) {
            m->selected = v.u.twi.addr;
            if (m->selected & 1u)
                latch_data(m);
            reply(m, TWI_COND_ACK, 1);
        }
    }
    if (!m->selected)
        return;
    if (v.u.twi.msg & TWI_COND_WRITE) {
        if (!on_bus(m)) {
            m->selected = 0;
            return; /* unplugged mid-transaction: no ACK */
        }
        reply(m, TWI_COND_ACK, 1);
        if (m->bytes_written++ == 0)
            m->reg_ptr = v.u.twi.data & 0x7Fu;
        else
            write_register(m, m->reg_ptr++, v.u.twi.data);
    }
    if (v.u.twi.msg & TWI_COND_READ) {
        uint8_t data = on_bus(m) ? read_register(m, m->reg_ptr) : 0xFF;
        m->reg_ptr = (uint8_t)((m->reg_ptr + 1u) & 0x7Fu);
        reply(m, TWI_COND_READ, data);
    }
}

void mpu_model_attach(mpu_model *m, avr_t *avr)
{
    static const char *names[2] = {"32<mpu6050.in", "8>mpu6050.out"};
    m->avr = avr;
    m->present = 0;
    m->selected = 0;
    on_bus(m);
    if (!m->present)
        power_on(m);
    m->irq = avr_alloc_irq(&avr->irq_pool, 0, 2, names);
    avr_irq_register_notify(m->irq + 0, bus_message, m);
    avr_connect_irq(m->irq + 1, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), m->irq + 0);
}
