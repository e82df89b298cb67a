# Six-position accelerometer calibration on the emulated board: 3 s still, then each pose
# (+x, -x, +y, -y, +z, -z up) held 5 s after a 1.5 s turn, then a tilted hold to check it.
# The sensor has bias and scale errors that the calibration must remove. (+-x up: pitch +-89.5,
# since scripts keep pitch inside +-90; cos 0.5 deg = 0.99996 g.)
name: six-pose
rate_hz: 200
seed: 21
interpolation: smooth
keyframes:
  - {t: 0, pitch: 0, roll: 0}
  - {t: 3, pitch: 0, roll: 0}
  - {t: 4.5, pitch: -89.5, roll: 0}
  - {t: 9.5, pitch: -89.5, roll: 0}
  - {t: 11, pitch: 89.5, roll: 0}
  - {t: 16, pitch: 89.5, roll: 0}
  - {t: 17.5, pitch: 0, roll: 90}
  - {t: 22.5, pitch: 0, roll: 90}
  - {t: 24, pitch: 0, roll: -90}
  - {t: 29, pitch: 0, roll: -90}
  - {t: 30.5, pitch: 0, roll: 0}
  - {t: 35.5, pitch: 0, roll: 0}
  - {t: 37, pitch: 0, roll: 180}
  - {t: 42, pitch: 0, roll: 180}
  - {t: 43.5, pitch: 30, roll: -20}
  - {t: 51.5, pitch: 30, roll: -20}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [30, -20, 25]
  accel_scale_error: [0.02, -0.015, 0.01]
