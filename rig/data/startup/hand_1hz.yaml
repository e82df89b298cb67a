# Start-up motion: picked up at reset, tilted around by hand (up to 30 deg, about 1 Hz, yaw drifting
# by 60 deg, 0.15 g of hand translation) for the first 3 s, then held still at a tilt.
# rig/startup.py: still from the first keyframe of the final hold (3 s); measured until the end.
name: hand_1hz
rate_hz: 200
seed: 11
duration: 8.0
interpolation: smooth
keyframes:
  - {t: 0.0, pitch: 5, roll: -4, yaw: 0}
  - {t: 0.5, pitch: 30, roll: 10, yaw: 15}
  - {t: 1.0, pitch: -20, roll: -25, yaw: 25}
  - {t: 1.5, pitch: 15, roll: 30, yaw: 40}
  - {t: 2.0, pitch: -30, roll: 5, yaw: 30}
  - {t: 2.5, pitch: 25, roll: -20, yaw: 50}
  - {t: 3.0, pitch: 12, roll: -8, yaw: 60}
  - {t: 8.0, pitch: 12, roll: -8, yaw: 60}
shake:
  - {from: 0.0, to: 3.0, amplitude_g: 0.15, freq_hz: 1.3, axis: [1, 0.4, 0.3]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [4, -3, 5]
  accel_scale_error: [0.004, -0.003, 0.005]
  gyro_scale_error: [0.01, -0.005, 0.0]
