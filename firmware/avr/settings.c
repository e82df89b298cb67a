#include "settings.h"

#include <avr/eeprom.h>

#include "crc16.h"

#define SETTINGS_MAGIC 0xA7u

typedef struct stored_cal {
    uint8_t magic;
    tf_accel_cal cal;
    uint16_t crc;
} stored_cal;

static stored_cal EEMEM ee_cal;

static uint16_t cal_crc(const tf_accel_cal *cal)
{
    return crc16_ccitt((const uint8_t *)cal, sizeof *cal);
}

uint8_t settings_load_accel_cal(tf_accel_cal *cal)
{
    stored_cal s;
    eeprom_read_block(&s, &ee_cal, sizeof s);
    if (s.magic == SETTINGS_MAGIC && s.crc == cal_crc(&s.cal) && s.cal.valid) {
        *cal = s.cal;
        return 1;
    }
    tf_accel_cal_identity(cal);
    return 0;
}

void settings_save_accel_cal(const tf_accel_cal *cal)
{
    stored_cal s;
    s.magic = SETTINGS_MAGIC;
    s.cal = *cal;
    s.crc = cal_crc(cal);
    eeprom_update_block(&s, &ee_cal, sizeof s);
}

void settings_clear_accel_cal(void)
{
    eeprom_update_byte(&ee_cal.magic, 0xFFu);
}
