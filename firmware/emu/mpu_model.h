/* Virtual MPU-6050 on simavr's TWI: a register file whose accelerometer and gyroscope registers
 * follow a tilt trajectory table on emulated time, with the sensor's errors modelled here. */
#ifndef TILT_EMU_MPU_MODEL_H
#define TILT_EMU_MPU_MODEL_H
#include <stdint.h>

#include <sim_avr.h>
#include <sim_irq.h>

#define MPU_MAX_UNPLUGS 16

/* Errors of the modelled sensor, SI-ish units as in the YAML script (g, deg/s, fractions). */
typedef struct mpu_errors {
    double accel_noise_g;     /* RMS per axis */
    double gyro_noise_dps;    /* RMS per axis */
    double accel_bias_g[3];
    double gyro_bias_dps[3];
    double accel_scale[3];    /* fraction: 0.01 = +1 % */
    double gyro_scale[3];
    uint64_t seed;
} mpu_errors;

/* Truth sampled at a fixed spacing: specific force (g) and angular rate (rad/s), board frame. */
typedef struct mpu_table {
    uint32_t n;
    double dt_s;
    double *rows; /* n rows of fx fy fz wx wy wz */
} mpu_table;

typedef struct mpu_model {
    avr_t *avr;
    avr_irq_t *irq; /* [0] bus to sensor, [1] sensor to bus */
    mpu_table table;
    mpu_errors err;
    uint8_t who_am_i;
    double unplug_from[MPU_MAX_UNPLUGS], unplug_to[MPU_MAX_UNPLUGS];
    int n_unplugs;
    uint8_t regs[128];
    uint8_t reg_ptr, selected, bytes_written, present;
    uint8_t latched[14];  /* data registers 0x3B..0x48 frozen at the start of a read */
} mpu_model;

/* Load the table file written by rig/board.py; returns 0, or -1 with a message on stderr. */
int mpu_table_load(mpu_table *t, const char *path);
/* Attach the model at address 0x68 to the TWI of avr. */
void mpu_model_attach(mpu_model *m, avr_t *avr);
/* The 16-bit counts the sensor would hold at emulated time t_s (exposed for self-checks). */
void mpu_model_counts(const mpu_model *m, double t_s, int16_t accel[3], int16_t gyro[3]);

#endif
