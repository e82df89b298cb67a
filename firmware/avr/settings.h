/* Accelerometer calibration kept in EEPROM, guarded by a magic byte and a CRC. */
#ifndef TILT_SETTINGS_H
#define TILT_SETTINGS_H
#include <stdint.h>

#include "accel_cal.h"

/* Load the stored calibration into *cal; returns 1 if a valid one was found (else identity). */
uint8_t settings_load_accel_cal(tf_accel_cal *cal);
void settings_save_accel_cal(const tf_accel_cal *cal);
/* Invalidate the stored calibration. */
void settings_clear_accel_cal(void);

#endif
