# Fixed trajectory of the tilt-filter accuracy check (rig/accuracy.py, `droplet-rig bench accuracy`,
# tests/firmware/test_accuracy*.py). The emulated board can run it too:
#   droplet-rig board --trajectory rig/data/accuracy.yaml
# Segments (rig/accuracy.py SEGMENTS): still start 0-3 s, slow tilts to 35 deg 3-20 s, flicks to
# 300 deg/s 20-28 s, to the shake pose 28-31 s, shaking 1.5 g at 5-10 Hz with the tilt steady
# 31-41 s, a full yaw turn at 30 deg pitch 41-52 s, level and hold 52-56 s.
name: accuracy
rate_hz: 200
seed: 3
duration: 56.0
interpolation: smooth
keyframes:
  - {t: 0, pitch: 0, roll: 0}
  - {t: 3, pitch: 0, roll: 0}
  - {t: 6, pitch: 35, roll: 0}
  - {t: 8, pitch: 35, roll: 0}
  - {t: 11, pitch: 0, roll: 35}
  - {t: 13, pitch: 0, roll: 35}
  - {t: 16, pitch: 0, roll: -35}
  - {t: 18, pitch: 0, roll: -35}
  - {t: 19.5, pitch: 0, roll: 0}
  - {t: 20, pitch: 0, roll: 0}
  # flicks: smoothstep over T peaks at 1.5 * angle / T = 300 deg/s
  - {t: 20.3, pitch: 60, roll: 0}
  - {t: 21, pitch: 60, roll: 0}
  - {t: 21.3, pitch: 0, roll: 0}
  - {t: 22, pitch: 0, roll: 0}
  - {t: 22.3, pitch: 0, roll: 60}
  - {t: 23, pitch: 0, roll: 60}
  - {t: 23.3, pitch: 0, roll: 0}
  - {t: 24, pitch: 0, roll: 0}
  - {t: 24.25, pitch: -50, roll: 0}
  - {t: 25, pitch: -50, roll: 0}
  - {t: 25.25, pitch: 0, roll: 0}
  - {t: 28, pitch: 0, roll: 0}
  # shake pose, held steady while shaken
  - {t: 30, pitch: 20, roll: 10}
  - {t: 41, pitch: 20, roll: 10}
  # a full yaw turn while tilted
  - {t: 43, pitch: 30, roll: 0, yaw: 0}
  - {t: 44, pitch: 30, roll: 0, yaw: 0}
  - {t: 50, pitch: 30, roll: 0, yaw: 360}
  - {t: 52, pitch: 30, roll: 0, yaw: 360}
  - {t: 54, pitch: 0, roll: 0, yaw: 360}
  - {t: 56, pitch: 0, roll: 0, yaw: 360}
shake:
  - {from: 31.0, to: 34.0, amplitude_g: 1.5, freq_hz: 7, axis: [1, 0, 0]}
  - {from: 35.0, to: 37.0, amplitude_g: 1.5, freq_hz: 10, axis: [0, 1, 0.5]}
  - {from: 38.0, to: 40.0, amplitude_g: 1.5, freq_hz: 5, axis: [0.3, 0.3, 1]}
sensor:
  accel_noise_mg: 3
  gyro_noise_dps: 0.05
  gyro_bias_dps: [2, -3, 1.5]
  accel_bias_mg: [30, -20, 25]
  accel_scale_error: [0.01, -0.008, 0.012]
  gyro_scale_error: [0, 0, 0]
  who_am_i: 0x68
