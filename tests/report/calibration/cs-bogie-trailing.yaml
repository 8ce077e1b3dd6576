# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [2453496.0, 0.038]
- [2535254.0, 0.05]
- [3168361.0, 0.072]
- [3433588.0, 0.1]
- [3433591.0, 0.15]
- [3433595.0, 0.3]
- [6210266.0, 0.4]
- [11497180.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  quantile_very_low: 0.99
  very_low_threshold: 0.05
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [3.3778506744742653, 670575.7448831318, 1795464.5607187506, 16368]
    0.05: [4.097468852152618, 1175412.4219427353, 2535253.506092641, 16368]
    0.072: [61115.69709102292, 1939436.3217164988, 3168360.8913718425, 5456]
    0.1: [964458.4625496925, 2619500.5620786706, 3433587.8601678913, 5456]
    0.15: [1765970.5423160777, 3153310.0607922086, 3930453.2474426, 5456]
    0.3: [2530729.653523432, 3546465.6068012374, 4328398.32769004, 5456]
    0.4: [6210266.119588049, 6994988.180986358, 7472194.712825479, 5456]
    0.56: [11497180.460629204, 12401593.059341418, 13198109.189209415, 5456]
  command: adhesion-edge calibrate
  suite: config/suites/calibration
  method: creep_slope
  assessment:
    method: creep_slope
    window: 4.0
    band_hz: [1.5, 6.0]
    window_kind: ewm
    combine: trailing
    fast_window: 1.0
    saturation_weight: 0.25
    settle: 2.0
  selection: all wheelsets, estimates after the RMS warm-up (Quality.WARMUP clear)
  runs:
    '0.038': [cal-mu0.038-120kmh-erri_high-s146, cal-mu0.038-120kmh-erri_low-s145,
      cal-mu0.038-140kmh-erri_high-s144, cal-mu0.038-140kmh-erri_low-s143, cal-mu0.038-160kmh-erri_high-s132,
      cal-mu0.038-160kmh-erri_low-s131, cal-mu0.038-180kmh-erri_high-s142, cal-mu0.038-180kmh-erri_low-s141,
      cal-mu0.038-200kmh-erri_high-s130, cal-mu0.038-200kmh-erri_high-s148, cal-mu0.038-200kmh-erri_low-s129,
      cal-mu0.038-200kmh-erri_low-s147]
    '0.05': [cal-mu0.050-120kmh-erri_high-s138, cal-mu0.050-120kmh-erri_low-s137,
      cal-mu0.050-140kmh-erri_high-s136, cal-mu0.050-140kmh-erri_low-s135, cal-mu0.050-160kmh-erri_high-s128,
      cal-mu0.050-160kmh-erri_low-s127, cal-mu0.050-180kmh-erri_high-s134, cal-mu0.050-180kmh-erri_low-s133,
      cal-mu0.050-200kmh-erri_high-s126, cal-mu0.050-200kmh-erri_high-s140, cal-mu0.050-200kmh-erri_low-s125,
      cal-mu0.050-200kmh-erri_low-s139]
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
    132, 133, 134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147,
    148]
