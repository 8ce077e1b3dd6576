# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [1591554.0, 0.038]
- [1911895.0, 0.05]
- [2876605.0, 0.072]
- [2876608.0, 0.1]
- [2876611.0, 0.15]
- [3082149.0, 0.3]
- [6527526.0, 0.4]
- [10997940.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [72846.88215907072, 765529.687890678, 1591553.7101952212, 115232]
    0.05: [330129.9786201174, 1185907.3416113318, 1911895.3393317065, 115232]
    0.072: [789831.8936545291, 1997438.8808238455, 2933572.7541017216, 115232]
    0.1: [1612625.0097027263, 2739880.3698730986, 3396918.905148826, 115232]
    0.15: [2388684.8311387193, 3196578.649470561, 3812945.974695168, 115232]
    0.3: [3082149.0422697854, 3648148.8471785346, 4207335.863529727, 115232]
    0.4: [6527526.378792814, 7047368.366803361, 7370212.907454626, 115232]
    0.56: [10997936.088589069, 12442181.864263795, 13032096.59792533, 115232]
  produced_by: 'helper C study: VehicleEstimator on simulator sensor streams (no CAN)
    of config/suites/calibration, assessment as in config/default.yaml; regenerate
    with adhesion-edge calibrate'
  runs: [cal-mu0.038-160kmh-erri_high-s132, cal-mu0.038-160kmh-erri_low-s131, cal-mu0.038-200kmh-erri_high-s130,
    cal-mu0.038-200kmh-erri_low-s129, cal-mu0.050-160kmh-erri_high-s128, cal-mu0.050-160kmh-erri_low-s127,
    cal-mu0.050-200kmh-erri_high-s126, cal-mu0.050-200kmh-erri_low-s125, cal-mu0.072-160kmh-erri_high-s124,
    cal-mu0.072-160kmh-erri_low-s123, cal-mu0.072-200kmh-erri_high-s122, cal-mu0.072-200kmh-erri_low-s121,
    cal-mu0.100-160kmh-erri_high-s120, cal-mu0.100-160kmh-erri_low-s119, cal-mu0.100-200kmh-erri_high-s118,
    cal-mu0.100-200kmh-erri_low-s117, cal-mu0.150-160kmh-erri_high-s116, cal-mu0.150-160kmh-erri_low-s115,
    cal-mu0.150-200kmh-erri_high-s114, cal-mu0.150-200kmh-erri_low-s113, cal-mu0.300-160kmh-erri_high-s112,
    cal-mu0.300-160kmh-erri_low-s111, cal-mu0.300-200kmh-erri_high-s110, cal-mu0.300-200kmh-erri_low-s109,
    cal-mu0.400-160kmh-erri_high-s108, cal-mu0.400-160kmh-erri_low-s107, cal-mu0.400-200kmh-erri_high-s106,
    cal-mu0.400-200kmh-erri_low-s105, cal-mu0.560-160kmh-erri_high-s104, cal-mu0.560-160kmh-erri_low-s103,
    cal-mu0.560-200kmh-erri_high-s102, cal-mu0.560-200kmh-erri_low-s101]
  overrides: []
