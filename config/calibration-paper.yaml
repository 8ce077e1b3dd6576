# adhesion-edge calibration: normalised force measure -> mu (edge/calibration.py)
method: paper
points:
- [7351.995, 0.038]
- [8697.421, 0.05]
- [12412.8, 0.072]
- [14391.94, 0.1]
- [17034.93, 0.15]
- [18391.12, 0.3]
- [22757.71, 0.4]
- [22757.73, 0.56]
provenance:
  statistic: mean
  pooled_non_monotone_levels: true
  measure_p5_median_p95_n:
    0.038: [2651.1786084203404, 5733.417494789943, 17306.557052040625, 5616]
    0.05: [3525.0328666121372, 7364.8703900031505, 18289.968748738196, 5616]
    0.072: [3257.865949301526, 9997.483329614435, 27167.793517054102, 5616]
    0.1: [4126.405037060584, 10266.118132771226, 30355.025539039376, 5616]
    0.15: [4851.106778949978, 16199.074970969807, 32066.799996133304, 5616]
    0.3: [6446.777545832839, 20742.051285359554, 30390.910555253457, 5616]
    0.4: [15351.135237773084, 22864.529818883464, 30526.845623710866, 5616]
    0.56: [16564.173522904497, 22354.914313584723, 30070.406613689716, 5616]
  command: adhesion-edge calibrate
  suite: config/suites/calibration
  method: paper
  assessment:
    method: paper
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
