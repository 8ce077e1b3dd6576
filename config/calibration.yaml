# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: creep_slope
points:
- [1669833.0, 0.038]
- [1773377.0, 0.05]
- [2914982.0, 0.072]
- [3399376.0, 0.1]
- [3399379.0, 0.15]
- [3399383.0, 0.3]
- [5709422.0, 0.4]
- [6315135.0, 0.56]
provenance:
  statistic: safe
  quantile: 0.95
  low_threshold: 0.15
  quantile_very_low: null
  very_low_threshold: 0.05
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [65270.6114285926, 816450.8460873946, 1669832.5661990722, 115232]
    0.05: [13179.278954531166, 1033464.6917777525, 1773377.2549866333, 115232]
    0.072: [32458.267276911254, 1915463.3155102828, 2914981.915711677, 115232]
    0.1: [1270450.059441116, 2685438.2184852436, 3399375.7248535114, 115232]
    0.15: [1320009.8537777422, 3101439.9085911307, 3795769.613262114, 115232]
    0.3: [2364368.0891113663, 3592295.634260565, 4299421.371370411, 115232]
    0.4: [5709422.169839166, 7003166.127881549, 7350791.667778206, 115232]
    0.56: [6315135.419400133, 12367666.204146422, 12933895.692349283, 115232]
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
