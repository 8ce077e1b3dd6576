# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [1647461.0, 0.038]
- [1780410.0, 0.05]
- [2903870.0, 0.072]
- [3400229.0, 0.1]
- [3400232.0, 0.15]
- [3400236.0, 0.3]
- [6726510.0, 0.4]
- [12042830.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  quantile_very_low: null
  very_low_threshold: 0.05
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [8945.72586675269, 790897.516432984, 1647460.529662991, 5456]
    0.05: [16612.662497755617, 1103725.8237152575, 1780409.5491541626, 5456]
    0.072: [605533.8231201515, 1926286.2590843907, 2903870.220845625, 5456]
    0.1: [1443451.9803108312, 2720585.1387736313, 3400228.7118902807, 5456]
    0.15: [2449740.683734051, 3191111.93513323, 3810886.0450898726, 5456]
    0.3: [3187860.6784542324, 3624551.70504984, 4372892.485596583, 5456]
    0.4: [6726509.626981492, 7067173.768901613, 7353776.2982815495, 5456]
    0.56: [12042827.284945829, 12471656.441272244, 13083243.799797472, 5456]
  command: adhesion-edge calibrate
  suite: config/suites/calibration
  method: creep_slope
  assessment:
    method: creep_slope
    window: 4.0
    band_hz: [1.5, 6.0]
    window_kind: ewm
    combine: vehicle_trailing
    fast_window: null
    saturation_weight: 0.5
    settle: 2.0
  selection: all wheelsets, estimates after the RMS warm-up (Quality.WARMUP clear)
  runs:
    '0.038': [cal-mu0.038-160kmh-erri_high-s132, cal-mu0.038-160kmh-erri_low-s131,
      cal-mu0.038-200kmh-erri_high-s130, cal-mu0.038-200kmh-erri_low-s129]
    '0.05': [cal-mu0.050-160kmh-erri_high-s128, cal-mu0.050-160kmh-erri_low-s127,
      cal-mu0.050-200kmh-erri_high-s126, cal-mu0.050-200kmh-erri_low-s125]
    '0.072': [cal-mu0.072-160kmh-erri_high-s124, cal-mu0.072-160kmh-erri_low-s123,
      cal-mu0.072-200kmh-erri_high-s122, cal-mu0.072-200kmh-erri_low-s121]
    '0.1': [cal-mu0.100-160kmh-erri_high-s120, cal-mu0.100-160kmh-erri_low-s119, cal-mu0.100-200kmh-erri_high-s118,
      cal-mu0.100-200kmh-erri_low-s117]
    '0.15': [cal-mu0.150-160kmh-erri_high-s116, cal-mu0.150-160kmh-erri_low-s115,
      cal-mu0.150-200kmh-erri_high-s114, cal-mu0.150-200kmh-erri_low-s113]
    '0.3': [cal-mu0.300-160kmh-erri_high-s112, cal-mu0.300-160kmh-erri_low-s111, cal-mu0.300-200kmh-erri_high-s110,
      cal-mu0.300-200kmh-erri_low-s109]
    '0.4': [cal-mu0.400-160kmh-erri_high-s108, cal-mu0.400-160kmh-erri_low-s107, cal-mu0.400-200kmh-erri_high-s106,
      cal-mu0.400-200kmh-erri_low-s105]
    '0.56': [cal-mu0.560-160kmh-erri_high-s104, cal-mu0.560-160kmh-erri_low-s103,
      cal-mu0.560-200kmh-erri_high-s102, cal-mu0.560-200kmh-erri_low-s101]
  seeds: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115,
    116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131,
    132]
