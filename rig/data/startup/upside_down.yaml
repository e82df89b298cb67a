# Start-up motion: held upside down (component side down) and tilted around by hand (1 Hz, up to
# 30 deg, some yaw) for 3 s after reset, then held still upside down.
name: upside_down
rate_hz: 200
seed: 16
duration: 8.0
interpolation: smooth
keyframes:
  - {t: 0.0, pitch: 0, roll: 180, yaw: 0}
  - {t: 0.5, pitch: 25, roll: 160, yaw: 15}
  - {t: 1.0, pitch: -20, roll: 205, yaw: 30}
  - {t: 1.5, pitch: 15, roll: 150, yaw: 20}
  - {t: 2.0, pitch: -30, roll: 190, yaw: 40}
  - {t: 2.5, pitch: 20, roll: 170, yaw: 45}
  - {t: 3.0, pitch: 8, roll: 172, yaw: 50}
  - {t: 8.0, pitch: 8, roll: 172, yaw: 50}
shake:
  - {from: 0.0, to: 3.0, amplitude_g: 0.15, freq_hz: 1.2, axis: [1, 0, 0.5]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [-2, 3, -1.5]
  accel_bias_mg: [-4, 3, 5]
  accel_scale_error: [0.003, 0.004, -0.005]
  gyro_scale_error: [0.0, 0.01, 0.0]
