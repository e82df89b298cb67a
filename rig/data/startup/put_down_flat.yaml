# Start-up motion: in the hand at reset (1 Hz, up to 30 deg), then put down flat on the desk at 3 s
# and left there.
name: put_down_flat
rate_hz: 200
seed: 15
duration: 8.0
interpolation: smooth
keyframes:
  - {t: 0.0, pitch: 20, roll: 10, yaw: 0}
  - {t: 0.5, pitch: -25, roll: 20, yaw: 20}
  - {t: 1.0, pitch: 30, roll: -15, yaw: 35}
  - {t: 1.5, pitch: -10, roll: -30, yaw: 20}
  - {t: 2.0, pitch: 25, roll: 15, yaw: 45}
  - {t: 2.5, pitch: 10, roll: -10, yaw: 50}
  - {t: 3.0, pitch: 0, roll: 0, yaw: 50}
  - {t: 8.0, pitch: 0, roll: 0, yaw: 50}
shake:
  - {from: 0.0, to: 2.5, amplitude_g: 0.2, freq_hz: 1.0, axis: [0.5, 0.5, 1]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [4, -3, 5]
  accel_scale_error: [0.004, -0.003, 0.005]
  gyro_scale_error: [0.01, -0.005, 0.0]
