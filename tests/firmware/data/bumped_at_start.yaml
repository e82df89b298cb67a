# Flat and still for 0.9 s, bumped (a 6 deg nudge and back, 0.9-2.2 s), then flat and still to 10 s:
# a LEVEL sent after the first 0.5 s still window is answered NOT_STILL, the next one OK.
name: bumped_at_start
rate_hz: 200
seed: 31
duration: 10
interpolation: smooth
keyframes:
  - {t: 0, pitch: 0, roll: 0}
  - {t: 0.9, pitch: 0, roll: 0}
  - {t: 1.5, pitch: 6, roll: -3}
  - {t: 2.2, pitch: 0, roll: 0}
  - {t: 10, pitch: 0, roll: 0}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [30, -20, 25]
