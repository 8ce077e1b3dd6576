# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [2078924.0, 0.038]
- [2710313.0, 0.05]
- [3302833.0, 0.072]
- [3509342.0, 0.1]
- [3509345.0, 0.15]
- [3509349.0, 0.3]
- [3582672.0, 0.4]
- [7147136.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  quantile_very_low: null
  very_low_threshold: 0.05
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [2.975224178173876, 969126.134306537, 2078924.0600370944, 5456]
    0.05: [3.552013933038631, 1499684.7043626576, 2710313.0493798717, 5456]
    0.072: [4.080746010070146, 2085120.3043961502, 3302832.6939831236, 5456]
    0.1: [4.363529688454096, 2667325.5184698477, 3509341.7422373085, 5456]
    0.15: [5.196664561985432, 3114306.343854704, 3831009.592942094, 5456]
    0.3: [4072.933198732923, 3434401.9431467494, 4253637.3515002085, 5456]
    0.4: [3582671.7422032477, 6741938.339789644, 7416111.254136332, 5456]
    0.56: [7147136.048682451, 11657111.509875117, 13019804.48253837, 5456]
  command: adhesion-edge calibrate
  suite: config/suites/calibration
  method: creep_slope
  assessment:
    method: creep_slope
    window: 4.0
    band_hz: [1.5, 6.0]
    window_kind: ewm
    combine: own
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
