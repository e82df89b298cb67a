/* TWI (I2C) master with timeouts: a loose wire or a stuck bus never hangs the board. Polled
 * transactions for set-up, and an interrupt-driven burst read for the per-tick sensor read. */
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

/* Interrupt-driven burst read: the TWI interrupt walks through the same steps as twi_read_regs
 * while the CPU sleeps or computes. IDLE -> (twi_async_start) BUSY -> DONE -> (twi_async_release)
 * IDLE. Call start and abort with interrupts off (from the timer interrupt). */
#define TWI_ASYNC_IDLE 0u
#define TWI_ASYNC_BUSY 1u
#define TWI_ASYNC_DONE 2u
/* Begin reading n bytes from reg of addr7 into buf (which must stay valid until DONE). */
void twi_async_start(uint8_t addr7, uint8_t reg, uint8_t *buf, uint8_t n);
/* TWI_ASYNC_IDLE, _BUSY or _DONE. */
uint8_t twi_async_state(void);
/* The finished read's result: TWI_OK, TWI_NACK, TWI_TIMEOUT or TWI_BUS (valid when DONE). */
uint8_t twi_async_result(void);
/* DONE -> IDLE: the buffer may be read into again. */
void twi_async_release(void);
/* Give up a read that is still BUSY (the bus is stuck): the TWI unit lets go of the pins and the
 * read finishes as TWI_TIMEOUT; call twi_bus_clear before the next transaction. */
void twi_async_abort(void);

#endif
