# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [1611664.0, 0.038]
- [1742108.0, 0.05]
- [2912038.0, 0.072]
- [3451717.0, 0.1]
- [3451721.0, 0.15]
- [3451724.0, 0.3]
- [6730793.0, 0.4]
- [12057860.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  quantile_very_low: null
  very_low_threshold: 0.05
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [5622.809076000852, 786658.7668126106, 1611664.2556022867, 5296]
    0.05: [38739.29588264201, 1104500.805354814, 1742108.11849304, 5296]
    0.072: [756341.3752836244, 1925483.5088357916, 2912037.85672404, 5296]
    0.1: [1605007.9278171808, 2694418.636563975, 3451717.1740815267, 5296]
    0.15: [2478733.0843864856, 3213376.117593978, 3785590.438700892, 5296]
    0.3: [3229716.7104705675, 3621145.742170438, 4315543.062907539, 5296]
    0.4: [6730793.135540513, 7055035.409329035, 7333390.46096318, 5296]
    0.56: [12057862.524603024, 12448194.67461221, 12955077.62584849, 5296]
  command: adhesion-edge calibrate
  suite: config/suites/calibration
  method: creep_slope
  assessment:
    method: creep_slope
    window: 5.0
    band_hz: [1.5, 6.0]
    window_kind: boxcar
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
