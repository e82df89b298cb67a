/* Polled TWI (I2C) master with timeouts: a loose wire or a stuck bus never hangs the board. */
#ifndef TILT_TWI_H
#define TILT_TWI_H
#include <stdint.h>

#define TWI_OK      0u
#define TWI_NACK    1u /* no device answered its address, or a data byte was not acknowledged */
#define TWI_TIMEOUT 2u /* TWINT never came: bus stuck; the TWI unit is reset */
#define TWI_BUS     3u /* unexpected status (bus error, arbitration lost) */

/* 400 kHz at 16 MHz. */
void twi_init(void);
/* Free a bus that a slave holds (SDA low) by clocking SCL by hand, then re-enable the TWI unit.
 * Done after a timeout and before each attempt to find a lost sensor. */
void twi_bus_clear(void);
/* Write one register of a 7-bit address device. */
uint8_t twi_write_reg(uint8_t addr7, uint8_t reg, uint8_t value);
/* Burst read n bytes from reg upwards (register pointer write, repeated start, read). */
uint8_t twi_read_regs(uint8_t addr7, uint8_t reg, uint8_t *buf, uint8_t n);

#endif
