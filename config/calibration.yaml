# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [1618445.0, 0.038]
- [1750242.0, 0.05]
- [2897349.0, 0.072]
- [3368379.0, 0.1]
- [3368382.0, 0.15]
- [3368386.0, 0.3]
- [6118177.0, 0.4]
- [9428735.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  quantile_very_low: null
  very_low_threshold: 0.05
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [1351.5957259868783, 763509.4716185832, 1618444.9518475484, 5776]
    0.05: [8546.686622100016, 925361.4319610307, 1750242.4371702878, 5776]
    0.072: [14907.771487561211, 1892935.591858937, 2897349.11375369, 5776]
    0.1: [1230298.3489654872, 2653621.7517813714, 3368378.7974649826, 5776]
    0.15: [1470611.3590429488, 3086323.8328549946, 3774591.6906970697, 5776]
    0.3: [1907179.254868957, 3568195.7195358938, 4308634.318697978, 5776]
    0.4: [6118176.610913026, 6988625.057178473, 7335794.041226566, 5776]
    0.56: [9428735.255720265, 12388064.991836768, 13014338.061700959, 5776]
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
