# Start-up motion: slow sweeps by hand (0.5 Hz, up to 30 deg, a 90 deg yaw turn) for 3 s after
# reset, then held still at -20 deg pitch.
name: hand_slow
rate_hz: 200
seed: 13
duration: 8.0
interpolation: smooth
keyframes:
  - {t: 0.0, pitch: -10, roll: 10, yaw: 0}
  - {t: 1.0, pitch: 30, roll: -20, yaw: 30}
  - {t: 2.0, pitch: -30, roll: 25, yaw: 60}
  - {t: 3.0, pitch: -20, roll: 5, yaw: 90}
  - {t: 8.0, pitch: -20, roll: 5, yaw: 90}
shake:
  - {from: 0.0, to: 3.0, amplitude_g: 0.1, freq_hz: 0.7, axis: [1, 1, 0]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [3, 2, -2]
  accel_bias_mg: [5, 4, -4]
  accel_scale_error: [0.005, 0.003, -0.004]
  gyro_scale_error: [0.0, 0.0, 0.0]
