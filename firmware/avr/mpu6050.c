#include "mpu6050.h"

#include "twi.h"

#define REG_SMPLRT_DIV   0x19u
#define REG_CONFIG       0x1Au
#define REG_GYRO_CONFIG  0x1Bu
#define REG_ACCEL_CONFIG 0x1Cu
#define REG_PWR_MGMT_1   0x6Bu
#define REG_WHO_AM_I     0x75u

static uint8_t accepted(uint8_t who)
{
    return (uint8_t)(who == 0x68u || who == 0x70u || who == 0x98u);
}

uint8_t mpu_init(void)
{
    uint8_t who = 0;
    if (twi_read_regs(MPU_ADDR, REG_WHO_AM_I, &who, 1) != TWI_OK || !accepted(who))
        return 0;
    if (twi_write_reg(MPU_ADDR, REG_PWR_MGMT_1, 0x01u) != TWI_OK   /* awake, PLL on x gyro */
        || twi_write_reg(MPU_ADDR, REG_SMPLRT_DIV, 0x00u) != TWI_OK /* 1 kHz / (1 + 0) */
        || twi_write_reg(MPU_ADDR, REG_CONFIG, 0x03u) != TWI_OK     /* DLPF_CFG 3 */
        || twi_write_reg(MPU_ADDR, REG_GYRO_CONFIG, 0x08u) != TWI_OK  /* FS_SEL 1: +-500 deg/s */
        || twi_write_reg(MPU_ADDR, REG_ACCEL_CONFIG, 0x08u) != TWI_OK) /* AFS_SEL 1: +-4 g */
        return 0;
    return who;
}

void mpu_decode(const uint8_t raw[MPU_DATA_LEN], int16_t accel[3], int16_t gyro[3])
{
    uint8_t i;
    for (i = 0; i < 3; i++) {
        accel[i] = (int16_t)(((uint16_t)raw[2 * i] << 8) | raw[2 * i + 1]);
        gyro[i] = (int16_t)(((uint16_t)raw[8 + 2 * i] << 8) | raw[8 + 2 * i + 1]); /* after temp */
    }
}
