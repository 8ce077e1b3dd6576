# adhesion-edge calibration: normalised force measure -> mu (edge/assess/calibration.py)
method: creep_slope
points:
- [0.3674343, 0.038]
- [0.3976321, 0.05]
- [0.5370665, 0.072]
- [0.735, 0.1]
- [0.75, 0.15]
- [0.7875, 0.56]
upper_points:
- [0.0430849, 0.038]
- [0.09388877, 0.05]
- [0.1314684, 0.072]
- [0.1751525, 0.1]
- [0.2548122, 0.15]
- [0.2866369, 0.3]
- [1.0, 0.56]
provenance:
  statistic: law_envelope
  quantile: 0.95
  quantile_very_low: 0.99
  low_threshold: 0.15
  very_low_threshold: 0.05
  law_margin: 0.5
  dry_floor: 0.75
  dry_ramp: 0.05
  wet_ceiling: 0.98
  measure_p5_median_p95_n:
    0.038:
      polach: [2.0281639880589321e-07, 0.04308489909534406, 0.10820331799677044, 3384]
      kalker_she: [0.06325582358776725, 0.12654486878020077, 0.23876274473803133,
        3384]
      fastsim: [0.05060264056622492, 0.13522725999956073, 0.24282755619915591, 3384]
    0.05:
      polach: [0.002128271194007677, 0.09388876744781753, 0.189812627713648, 3379]
      kalker_she: [0.11704155073568025, 0.20607727639192747, 0.2679200103448305, 3379]
      fastsim: [0.10356305065814574, 0.22984624231538703, 0.31076299648869027, 3379]
    0.072:
      polach: [0.05725808115464775, 0.13146842544804466, 0.22413335303860438, 1128]
      kalker_she: [0.2624318929034171, 0.34869584078691496, 0.4013478047703214, 1128]
      fastsim: [0.19450758664923695, 0.32622987911682844, 0.3895085940866566, 1128]
    0.1:
      polach: [0.07901181656376656, 0.17515251558891815, 0.25004800920937287, 1128]
      kalker_she: [0.4097866900090106, 0.47318100840880434, 0.5551277486564284, 1128]
      fastsim: [0.30584403072653626, 0.37876417482460634, 0.42511889380678175, 1128]
    0.15:
      polach: [0.16761844599082565, 0.25481224737458974, 0.28721130684975277, 1128]
      kalker_she: [0.6644678738156069, 0.8068565117215466, 0.8757200169352191, 1128]
      fastsim: [0.3957219759535312, 0.4669676095199718, 0.4925954994789156, 1128]
    0.3:
      polach: [0.22563052157791746, 0.2866368940256661, 0.3263197339817243, 1128]
      kalker_she: [0.8902433451976033, 0.9461380081659072, 1.0029028566619067, 1128]
      fastsim: [0.6219591799656856, 0.6703254548297317, 0.7004520920159895, 1128]
    0.56:
      polach: [0.9500832560208687, 1.0, 1.0280112845903058, 1128]
      kalker_she: [0.9524429294761517, 1.0, 1.0358839491860323, 1128]
      fastsim: [0.9526980204916816, 1.0, 1.0284339667829732, 1128]
  command: adhesion-edge calibrate
  suite: config/suites/lolo-calibration
  laws: [polach, kalker_she, fastsim]
  dry_baselines: {polach: 12430017.630660877, kalker_she: 16934423.63975542, fastsim: 11294874.252791127}
  method: creep_slope
  assessment:
    method: creep_slope
    window: 4.0
    band_hz: [1.5, 6.0]
    window_kind: ewm
    combine: vehicle_trailing
    fast_window: 1.0
    saturation_weight: 0.25
    dry_baseline: 12430000.0
    settle: 2.0
  selection: all wheelsets, estimates after the RMS warm-up (Quality.WARMUP clear)
  runs:
    '0.038': [fastsim/lolo-cal-mu0.038-140kmh-erri_low-s4027, fastsim/lolo-cal-mu0.038-160kmh-erri_high-s4014,
      fastsim/lolo-cal-mu0.038-180kmh-erri_high-s4026, fastsim/lolo-cal-mu0.038-180kmh-erri_low-s4025,
      fastsim/lolo-cal-mu0.038-200kmh-erri_high-s4028, fastsim/lolo-cal-mu0.038-200kmh-erri_low-s4013,
      kalker_she/lolo-cal-mu0.038-140kmh-erri_low-s4027, kalker_she/lolo-cal-mu0.038-160kmh-erri_high-s4014,
      kalker_she/lolo-cal-mu0.038-180kmh-erri_high-s4026, kalker_she/lolo-cal-mu0.038-180kmh-erri_low-s4025,
      kalker_she/lolo-cal-mu0.038-200kmh-erri_high-s4028, kalker_she/lolo-cal-mu0.038-200kmh-erri_low-s4013,
      polach/lolo-cal-mu0.038-140kmh-erri_low-s4027, polach/lolo-cal-mu0.038-160kmh-erri_high-s4014,
      polach/lolo-cal-mu0.038-180kmh-erri_high-s4026, polach/lolo-cal-mu0.038-180kmh-erri_low-s4025,
      polach/lolo-cal-mu0.038-200kmh-erri_high-s4028, polach/lolo-cal-mu0.038-200kmh-erri_low-s4013]
    '0.05': [fastsim/lolo-cal-mu0.050-140kmh-erri_low-s4023, fastsim/lolo-cal-mu0.050-160kmh-erri_high-s4012,
      fastsim/lolo-cal-mu0.050-180kmh-erri_high-s4022, fastsim/lolo-cal-mu0.050-180kmh-erri_low-s4021,
      fastsim/lolo-cal-mu0.050-200kmh-erri_high-s4024, fastsim/lolo-cal-mu0.050-200kmh-erri_low-s4011,
      kalker_she/lolo-cal-mu0.050-140kmh-erri_low-s4023, kalker_she/lolo-cal-mu0.050-160kmh-erri_high-s4012,
      kalker_she/lolo-cal-mu0.050-180kmh-erri_high-s4022, kalker_she/lolo-cal-mu0.050-180kmh-erri_low-s4021,
      kalker_she/lolo-cal-mu0.050-200kmh-erri_high-s4024, kalker_she/lolo-cal-mu0.050-200kmh-erri_low-s4011,
      polach/lolo-cal-mu0.050-140kmh-erri_low-s4023, polach/lolo-cal-mu0.050-160kmh-erri_high-s4012,
      polach/lolo-cal-mu0.050-180kmh-erri_high-s4022, polach/lolo-cal-mu0.050-180kmh-erri_low-s4021,
      polach/lolo-cal-mu0.050-200kmh-erri_high-s4024, polach/lolo-cal-mu0.050-200kmh-erri_low-s4011]
    '0.072': [fastsim/lolo-cal-mu0.072-160kmh-erri_high-s4010, fastsim/lolo-cal-mu0.072-200kmh-erri_low-s4009,
      kalker_she/lolo-cal-mu0.072-160kmh-erri_high-s4010, kalker_she/lolo-cal-mu0.072-200kmh-erri_low-s4009,
      polach/lolo-cal-mu0.072-160kmh-erri_high-s4010, polach/lolo-cal-mu0.072-200kmh-erri_low-s4009]
    '0.1': [fastsim/lolo-cal-mu0.100-160kmh-erri_high-s4008, fastsim/lolo-cal-mu0.100-200kmh-erri_low-s4007,
      kalker_she/lolo-cal-mu0.100-160kmh-erri_high-s4008, kalker_she/lolo-cal-mu0.100-200kmh-erri_low-s4007,
      polach/lolo-cal-mu0.100-160kmh-erri_high-s4008, polach/lolo-cal-mu0.100-200kmh-erri_low-s4007]
    '0.15': [fastsim/lolo-cal-mu0.150-160kmh-erri_high-s4006, fastsim/lolo-cal-mu0.150-200kmh-erri_low-s4005,
      kalker_she/lolo-cal-mu0.150-160kmh-erri_high-s4006, kalker_she/lolo-cal-mu0.150-200kmh-erri_low-s4005,
      polach/lolo-cal-mu0.150-160kmh-erri_high-s4006, polach/lolo-cal-mu0.150-200kmh-erri_low-s4005]
    '0.3': [fastsim/lolo-cal-mu0.300-160kmh-erri_high-s4004, fastsim/lolo-cal-mu0.300-200kmh-erri_low-s4003,
      kalker_she/lolo-cal-mu0.300-160kmh-erri_high-s4004, kalker_she/lolo-cal-mu0.300-200kmh-erri_low-s4003,
      polach/lolo-cal-mu0.300-160kmh-erri_high-s4004, polach/lolo-cal-mu0.300-200kmh-erri_low-s4003]
    '0.56': [fastsim/lolo-cal-mu0.560-160kmh-erri_high-s4002, fastsim/lolo-cal-mu0.560-200kmh-erri_low-s4001,
      kalker_she/lolo-cal-mu0.560-160kmh-erri_high-s4002, kalker_she/lolo-cal-mu0.560-200kmh-erri_low-s4001,
      polach/lolo-cal-mu0.560-160kmh-erri_high-s4002, polach/lolo-cal-mu0.560-200kmh-erri_low-s4001]
  seeds: [4001, 4002, 4003, 4004, 4005, 4006, 4007, 4008, 4009, 4010, 4011, 4012,
    4013, 4014, 4021, 4022, 4023, 4024, 4025, 4026, 4027, 4028]
