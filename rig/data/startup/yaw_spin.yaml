# Start-up motion: turned about the vertical by 270 deg while tilted 25 deg and wobbling (1.5 Hz),
# for 3 s after reset, then held still.
name: yaw_spin
rate_hz: 200
seed: 14
duration: 8.0
interpolation: smooth
keyframes:
  - {t: 0.0, pitch: 25, roll: 0, yaw: 0}
  - {t: 0.33, pitch: 15, roll: 15, yaw: 30}
  - {t: 0.67, pitch: 28, roll: -10, yaw: 60}
  - {t: 1.0, pitch: 20, roll: 12, yaw: 100}
  - {t: 1.33, pitch: 30, roll: -5, yaw: 140}
  - {t: 1.67, pitch: 18, roll: 10, yaw: 180}
  - {t: 2.0, pitch: 26, roll: -12, yaw: 210}
  - {t: 2.33, pitch: 15, roll: 8, yaw: 240}
  - {t: 2.67, pitch: 28, roll: -6, yaw: 260}
  - {t: 3.0, pitch: 22, roll: 6, yaw: 270}
  - {t: 8.0, pitch: 22, roll: 6, yaw: 270}
shake:
  - {from: 0.0, to: 3.0, amplitude_g: 0.15, freq_hz: 1.5, axis: [0, 1, 0.3]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [1.5, -2, 3]
  accel_bias_mg: [3, 3, -5]
  accel_scale_error: [0.002, -0.004, 0.003]
  gyro_scale_error: [-0.01, 0.0, 0.01]
