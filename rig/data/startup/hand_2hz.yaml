# Start-up motion: quick hand wobbles (2 Hz, up to 20 deg, yaw swinging by 40 deg, 0.3 g of hand
# translation) for 3 s after reset, then held still at 15 deg roll.
name: hand_2hz
rate_hz: 200
seed: 12
duration: 8.0
interpolation: smooth
keyframes:
  - {t: 0.0, pitch: 0, roll: 0, yaw: 0}
  - {t: 0.25, pitch: 20, roll: -10, yaw: 20}
  - {t: 0.5, pitch: -15, roll: 15, yaw: -10}
  - {t: 0.75, pitch: 18, roll: 20, yaw: 30}
  - {t: 1.0, pitch: -20, roll: -15, yaw: 0}
  - {t: 1.25, pitch: 10, roll: 20, yaw: 40}
  - {t: 1.5, pitch: -18, roll: -5, yaw: 10}
  - {t: 1.75, pitch: 20, roll: 10, yaw: -20}
  - {t: 2.0, pitch: -10, roll: -20, yaw: 20}
  - {t: 2.25, pitch: 15, roll: 18, yaw: 0}
  - {t: 2.5, pitch: -20, roll: 0, yaw: 30}
  - {t: 2.75, pitch: 5, roll: -18, yaw: 10}
  - {t: 3.0, pitch: 0, roll: 15, yaw: 20}
  - {t: 8.0, pitch: 0, roll: 15, yaw: 20}
shake:
  - {from: 0.0, to: 3.0, amplitude_g: 0.3, freq_hz: 2.0, axis: [0.3, 1, 0.5]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [-2.5, 1.5, 3]
  accel_bias_mg: [-3, 5, 2]
  accel_scale_error: [-0.003, 0.004, 0.002]
  gyro_scale_error: [0.0, 0.01, -0.01]
