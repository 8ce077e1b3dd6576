# Two boxes per wheelset: the default node map (left-hand axlebox boxes WS1-WS4, bogie boxes BG1,
# BG2) plus a box on each right-hand axlebox (WS1R-WS4R), mounted as its left-hand partner but at
# y = -1.0 m. Use it as the service config (`--config config/two-boxes.yaml`) or copy its node map; a
# user's node map replaces the default's whole, every other key keeps the default.
# The right-hand boxes send the three channels the fusion uses (a_x, a_y, yaw rate) in one 8-byte frame
# per sample (DBC messages WSnR_Sample, WSnR_Status): bus load `python -m edge.sim.busload`.
# Fusion (edge/estimate/conditioning.py): lateral acceleration and yaw rate averaged over the two boxes,
# yaw acceleration from the difference of their longitudinal accelerations over their lateral distance
# (conditioning.pair_yaw_crossover_hz), and the yaw acceleration as the estimator's 5th measurement
# (estimator.tuning.yaw_acceleration_noise).
nodes:
  WS1:
    role: wheelset
    index: 1
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 0.0]
    status_message: WS1_Status
    timeout: 0.05
    signals:
      ax: {message: WS1_Accel, signal: AccelX}
      ay: {message: WS1_Accel, signal: AccelY}
      az: {message: WS1_Accel, signal: AccelZ}
      gx: {message: WS1_Gyro, signal: GyroX}
      gy: {message: WS1_Gyro, signal: GyroY}
      gz: {message: WS1_Gyro, signal: GyroZ}
  WS2:
    role: wheelset
    index: 2
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 180.0]
    status_message: WS2_Status
    timeout: 0.05
    signals:
      ax: {message: WS2_Accel, signal: AccelX}
      ay: {message: WS2_Accel, signal: AccelY}
      az: {message: WS2_Accel, signal: AccelZ}
      gx: {message: WS2_Gyro, signal: GyroX}
      gy: {message: WS2_Gyro, signal: GyroY}
      gz: {message: WS2_Gyro, signal: GyroZ}
  WS3:
    role: wheelset
    index: 3
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 0.0]
    status_message: WS3_Status
    timeout: 0.05
    signals:
      ax: {message: WS3_Accel, signal: AccelX}
      ay: {message: WS3_Accel, signal: AccelY}
      az: {message: WS3_Accel, signal: AccelZ}
      gx: {message: WS3_Gyro, signal: GyroX}
      gy: {message: WS3_Gyro, signal: GyroY}
      gz: {message: WS3_Gyro, signal: GyroZ}
  WS4:
    role: wheelset
    index: 4
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 180.0]
    status_message: WS4_Status
    timeout: 0.05
    signals:
      ax: {message: WS4_Accel, signal: AccelX}
      ay: {message: WS4_Accel, signal: AccelY}
      az: {message: WS4_Accel, signal: AccelZ}
      gx: {message: WS4_Gyro, signal: GyroX}
      gy: {message: WS4_Gyro, signal: GyroY}
      gz: {message: WS4_Gyro, signal: GyroZ}
  BG1:
    role: bogie
    index: 1
    position: [0.6, 0.9, 0.25]
    orientation_deg: [0.0, 0.0, 90.0]
    status_message: BG1_Status
    timeout: 0.05
    signals:
      ax: {message: BG1_Accel, signal: AccelX}
      ay: {message: BG1_Accel, signal: AccelY}
      az: {message: BG1_Accel, signal: AccelZ}
      gx: {message: BG1_Gyro, signal: GyroX}
      gy: {message: BG1_Gyro, signal: GyroY}
      gz: {message: BG1_Gyro, signal: GyroZ}
  BG2:
    role: bogie
    index: 2
    position: [0.6, 0.9, 0.25]
    orientation_deg: [0.0, 0.0, 90.0]
    status_message: BG2_Status
    timeout: 0.05
    signals:
      ax: {message: BG2_Accel, signal: AccelX}
      ay: {message: BG2_Accel, signal: AccelY}
      az: {message: BG2_Accel, signal: AccelZ}
      gx: {message: BG2_Gyro, signal: GyroX}
      gy: {message: BG2_Gyro, signal: GyroY}
      gz: {message: BG2_Gyro, signal: GyroZ}
  WS1R:
    role: wheelset
    index: 1
    position: [0.0, -1.0, 0.0]
    orientation_deg: [0.0, 0.0, 0.0]
    status_message: WS1R_Status
    timeout: 0.05
    signals:
      ax: {message: WS1R_Sample, signal: AccelX}
      ay: {message: WS1R_Sample, signal: AccelY}
      gz: {message: WS1R_Sample, signal: GyroZ}
  WS2R:
    role: wheelset
    index: 2
    position: [0.0, -1.0, 0.0]
    orientation_deg: [0.0, 0.0, 180.0]
    status_message: WS2R_Status
    timeout: 0.05
    signals:
      ax: {message: WS2R_Sample, signal: AccelX}
      ay: {message: WS2R_Sample, signal: AccelY}
      gz: {message: WS2R_Sample, signal: GyroZ}
  WS3R:
    role: wheelset
    index: 3
    position: [0.0, -1.0, 0.0]
    orientation_deg: [0.0, 0.0, 0.0]
    status_message: WS3R_Status
    timeout: 0.05
    signals:
      ax: {message: WS3R_Sample, signal: AccelX}
      ay: {message: WS3R_Sample, signal: AccelY}
      gz: {message: WS3R_Sample, signal: GyroZ}
  WS4R:
    role: wheelset
    index: 4
    position: [0.0, -1.0, 0.0]
    orientation_deg: [0.0, 0.0, 180.0]
    status_message: WS4R_Status
    timeout: 0.05
    signals:
      ax: {message: WS4R_Sample, signal: AccelX}
      ay: {message: WS4R_Sample, signal: AccelY}
      gz: {message: WS4R_Sample, signal: GyroZ}

conditioning:
  # the bogie boxes' yaw from their longitudinal accelerometer too (above 0.1 Hz), so that the wheelset's
  # and the bogie's yaw angles pass the same (accelerometer) filter of the part: M_FF rests on their
  # small difference, and the gyro's and the accelerometer's filter delays differ (docs/sensors.md)
  yaw_from_accel_hz: 0.1
