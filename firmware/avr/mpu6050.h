/* MPU-6050 on the GY-521 (address 0x68, AD0 low): set-up and burst read of the raw counts. */
#ifndef TILT_MPU6050_H
#define TILT_MPU6050_H
#include <stdint.h>

#define MPU_ADDR 0x68u

/* Wake the sensor and configure it: clock from the x gyro PLL, DLPF 44 Hz (accel) / 42 Hz (gyro),
 * 1 kHz internal rate, accel +-4 g (8192 counts/g), gyro +-500 deg/s (65.5 counts/(deg/s)).
 * Returns the WHO_AM_I value (0x68; clones 0x70, 0x98), or 0 when no accepted sensor answers. */
uint8_t mpu_init(void);
/* The data registers read in one burst at each tick: accel x,y,z, temperature, gyro x,y,z. */
#define MPU_DATA_REG 0x3Bu /* ACCEL_XOUT_H */
#define MPU_DATA_LEN 14u
/* Accel x,y,z and gyro x,y,z counts from the MPU_DATA_LEN bytes of a burst read. */
void mpu_decode(const uint8_t raw[MPU_DATA_LEN], int16_t accel[3], int16_t gyro[3]);

#endif
