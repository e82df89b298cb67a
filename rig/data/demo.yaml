# Bundled demo tilt script: holds, tilts both ways, a yaw turn while tilted, shaking, and faults.
name: demo-tilt
rate_hz: 200
seed: 42
duration: 14.0
interpolation: smooth
keyframes:
  - {t: 0.0, pitch: 0, roll: 0}
  - {t: 2.0, pitch: 0, roll: 0}
  - {t: 3.5, pitch: 30, roll: 0}
  - {t: 5.0, pitch: 30, roll: 0}
  - {t: 6.5, pitch: -20, roll: 25}
  - {t: 8.0, pitch: -20, roll: 25, yaw: 90}
  - {t: 10.0, pitch: 0, roll: -35, yaw: 90}
  - {t: 12.0, pitch: 0, roll: 0, yaw: 0}
shake:
  - {from: 12.5, to: 13.5, amplitude_g: 1.0, freq_hz: 6, axis: [1, 1, 0]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [30, -20, 25]
  who_am_i: 0x68
faults:
  - {at: 4.0, kind: garbage, bytes: 40}
  - {at: 5.5, kind: crc_error}
  - {at: 7.0, kind: gap, duration: 0.2}
  - {at: 9.0, kind: truncate}
  - {at: 11.0, kind: unplug, duration: 0.5}
