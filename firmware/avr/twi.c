#include "twi.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/delay.h>
#include <util/twi.h>

/* About 3 ms at 16 MHz (a 400 kHz byte takes 23 us); far shorter than the watchdog period. */
#define TWI_SPIN_LIMIT 6000u
#define SDA_BIT PC4
#define SCL_BIT PC5

void twi_init(void)
{
    PORTC |= _BV(SDA_BIT) | _BV(SCL_BIT); /* weak internal pull-ups; the GY-521 carries its own */
    TWSR = 0;                      /* prescaler 1 */
    TWBR = (uint8_t)((F_CPU / 400000UL - 16u) / 2u);
    TWCR = _BV(TWEN);
}

void twi_bus_clear(void)
{
    uint8_t i;
    TWCR = 0; /* the TWI unit lets go of the pins */
    /* A slave reset in the middle of a read may hold SDA low; up to nine clocks (open drain:
     * driven low, or released to the pull-up) let it finish its byte and release the bus. */
    for (i = 0; i < 9 && !(PINC & _BV(SDA_BIT)); i++) {
        DDRC |= _BV(SCL_BIT);
        PORTC &= (uint8_t)~_BV(SCL_BIT);
        _delay_us(5);
        DDRC &= (uint8_t)~_BV(SCL_BIT);
        PORTC |= _BV(SCL_BIT);
        _delay_us(5);
    }
    TWCR = _BV(TWEN);
}

/* Start the next bus action and wait for TWINT; returns the status code, or 0xFF on timeout. */
static uint8_t twi_do(uint8_t control)
{
    uint16_t spin = 0;
    TWCR = (uint8_t)(control | _BV(TWINT) | _BV(TWEN));
    while (!(TWCR & _BV(TWINT)))
        if (++spin >= TWI_SPIN_LIMIT)
            return 0xFF;
    return TW_STATUS;
}

static void twi_stop(void)
{
    uint16_t spin = 0;
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
    while ((TWCR & _BV(TWSTO)) && ++spin < TWI_SPIN_LIMIT)
        ;
}

static uint8_t fail(uint8_t status)
{
    if (status == 0xFF) {
        twi_bus_clear();
        return TWI_TIMEOUT;
    }
    twi_stop();
    /* simavr 1.6 reports a NACK after an address as 0x30; real silicon as 0x20 or 0x48. */
    if (status == TW_MT_SLA_NACK || status == TW_MR_SLA_NACK || status == TW_MT_DATA_NACK)
        return TWI_NACK;
    return TWI_BUS;
}

static uint8_t start_and_address(uint8_t sla, uint8_t repeated)
{
    uint8_t s = twi_do(_BV(TWSTA));
    (void)repeated; /* a repeated start may be reported as either code */
    if (s != TW_START && s != TW_REP_START)
        return s;
    TWDR = sla;
    s = twi_do(0);
    /* Datasheet: 0x18 (SLA+W ACK) / 0x40 (SLA+R ACK). simavr 1.6 gives 0x28 after SLA+W. */
    if (s == TW_MT_SLA_ACK || s == TW_MR_SLA_ACK || ((sla & 1u) == 0 && s == TW_MT_DATA_ACK))
        return 0;
    return s;
}

static uint8_t write_byte(uint8_t b)
{
    uint8_t s;
    TWDR = b;
    s = twi_do(0);
    return s == TW_MT_DATA_ACK ? 0 : s;
}

uint8_t twi_write_reg(uint8_t addr7, uint8_t reg, uint8_t value)
{
    uint8_t s = start_and_address((uint8_t)(addr7 << 1), 0);
    if (s == 0)
        s = write_byte(reg);
    if (s == 0)
        s = write_byte(value);
    if (s != 0)
        return fail(s);
    twi_stop();
    return TWI_OK;
}

uint8_t twi_read_regs(uint8_t addr7, uint8_t reg, uint8_t *buf, uint8_t n)
{
    uint8_t i, s = start_and_address((uint8_t)(addr7 << 1), 0);
    if (s == 0)
        s = write_byte(reg);
    if (s == 0)
        s = start_and_address((uint8_t)((addr7 << 1) | 1u), 1);
    for (i = 0; s == 0 && i < n; i++) {
        uint8_t last = (uint8_t)(i + 1u == n);
        s = twi_do(last ? 0 : _BV(TWEA));
        if (s == (last ? TW_MR_DATA_NACK : TW_MR_DATA_ACK)) {
            buf[i] = TWDR;
            s = 0;
        }
    }
    if (s != 0)
        return fail(s);
    twi_stop();
    return TWI_OK;
}

/* Interrupt-driven burst read. Each TWI interrupt checks the status of the step just done and
 * starts the next: START, SLA+W, register, repeated START, SLA+R, n data bytes, STOP. */
enum { STEP_START, STEP_SLA_W, STEP_REG, STEP_REP_START, STEP_SLA_R, STEP_DATA };

static volatile uint8_t async_state = TWI_ASYNC_IDLE;
static uint8_t async_result, async_step, async_sla, async_reg, async_n, async_i;
static uint8_t *async_buf;

static void async_go(uint8_t control)
{
    TWCR = (uint8_t)(control | _BV(TWINT) | _BV(TWEN) | _BV(TWIE));
}

static void async_finish(uint8_t result)
{
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO); /* STOP; no wait: the next read is a tick away */
    async_result = result;
    async_state = TWI_ASYNC_DONE;
}

void twi_async_start(uint8_t addr7, uint8_t reg, uint8_t *buf, uint8_t n)
{
    async_sla = (uint8_t)(addr7 << 1);
    async_reg = reg;
    async_buf = buf;
    async_n = n;
    async_i = 0;
    async_step = STEP_START;
    async_state = TWI_ASYNC_BUSY;
    async_go(_BV(TWSTA));
}

uint8_t twi_async_state(void)
{
    return async_state;
}

uint8_t twi_async_result(void)
{
    return async_result;
}

void twi_async_release(void)
{
    async_state = TWI_ASYNC_IDLE;
}

void twi_async_abort(void)
{
    TWCR = 0;
    async_result = TWI_TIMEOUT;
    async_state = TWI_ASYNC_DONE;
}

static uint8_t async_failure(uint8_t s)
{
    return (s == TW_MT_SLA_NACK || s == TW_MR_SLA_NACK || s == TW_MT_DATA_NACK) ? TWI_NACK : TWI_BUS;
}

/* Kept lean (it runs 20 times a read): the data bytes, 14 of the 20, take the first branch. */
ISR(TWI_vect)
{
    uint8_t s = TW_STATUS, step = async_step;
    if (async_state != TWI_ASYNC_BUSY) { /* a stray interrupt after an abort: stay quiet */
        TWCR = (uint8_t)(TWCR & (uint8_t)~_BV(TWIE));
        return;
    }
    if (step == STEP_DATA) {
        uint8_t i = async_i, last = (uint8_t)(i + 1u == async_n);
        if (s == (last ? TW_MR_DATA_NACK : TW_MR_DATA_ACK)) {
            async_buf[i] = TWDR;
            async_i = ++i;
            if (last)
                async_finish(TWI_OK);
            else
                async_go(i + 1u < async_n ? _BV(TWEA) : 0); /* NACK the last byte */
            return;
        }
    } else if (step == STEP_START || step == STEP_REP_START) {
        if (s == TW_START || s == TW_REP_START) {
            TWDR = step == STEP_START ? async_sla : (uint8_t)(async_sla | 1u);
            async_step = (uint8_t)(step + 1u); /* SLA_W after START, SLA_R after REP_START */
            async_go(0);
            return;
        }
    } else if (step == STEP_SLA_R) {
        if (s == TW_MR_SLA_ACK) {
            async_step = STEP_DATA;
            async_go(async_n > 1u ? _BV(TWEA) : 0);
            return;
        }
    } else if (s == TW_MT_DATA_ACK || (step == STEP_SLA_W && s == TW_MT_SLA_ACK)) {
        /* 0x18 after SLA+W on silicon; simavr 1.6 reports 0x28 */
        if (step == STEP_SLA_W) {
            TWDR = async_reg;
            async_step = STEP_REG;
            async_go(0);
        } else {
            async_step = STEP_REP_START;
            async_go(_BV(TWSTA));
        }
        return;
    }
    async_finish(async_failure(s));
}
