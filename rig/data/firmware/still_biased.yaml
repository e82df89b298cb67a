# Board flat on the desk for 70 s, with MPU-6050-like errors: the default emulated board of the
# hardware tests (a real board on the desk sees about the same).
name: still-biased
rate_hz: 200
seed: 11
duration: 70
keyframes:
  - {t: 0, pitch: 0, roll: 0}
  - {t: 70, pitch: 0, roll: 0}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [30, -20, 25]
