# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [1872547.0, 0.038]
- [2159883.0, 0.05]
- [2594125.0, 0.072]
- [2615396.0, 0.1]
- [2615398.0, 0.15]
- [2989308.0, 0.3]
- [6491287.0, 0.4]
- [11760650.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [212120.01946871553, 969717.0431046116, 1872547.2184761767, 110486]
    0.05: [167960.21760063854, 1188767.1447894564, 2159882.754125078, 110986]
    0.072: [198727.5077171953, 1574663.8209305021, 2594125.4680661554, 112102]
    0.1: [468098.73438074597, 2180629.5857195165, 3298365.483405986, 114216]
    0.15: [2078090.3699741615, 3202793.0965358578, 3996544.506803956, 115232]
    0.3: [2989308.0097283376, 3625881.4749541427, 4351173.874338349, 115232]
    0.4: [6491286.620719322, 7045101.419797352, 7430160.619524366, 115232]
    0.56: [11760650.903025303, 12473245.181073036, 13116485.26879984, 115232]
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
