# Still start, a tilt, a flick and shaking: the board is never still from 2.5 s to 12 s.
name: moving
rate_hz: 200
seed: 5
duration: 14
interpolation: smooth
keyframes:
  - {t: 0, pitch: 0, roll: 0}
  - {t: 2.5, pitch: 0, roll: 0}
  - {t: 5, pitch: 30, roll: -15}
  - {t: 5.3, pitch: 10, roll: 20, yaw: 40}
  - {t: 8, pitch: -20, roll: 5, yaw: 90}
  - {t: 12, pitch: 0, roll: 0, yaw: 180}
  - {t: 14, pitch: 0, roll: 0, yaw: 180}
shake:
  - {from: 8, to: 12, amplitude_g: 1.0, freq_hz: 7, axis: [1, 0, 0]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [30, -20, 25]
  accel_scale_error: [0.01, -0.01, 0.005]
  gyro_scale_error: [0.02, 0.0, -0.01]
