# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.560-160kmh-erri_high-s104
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 104
adhesion: {base: 0.56}
track: {irregularity: erri_high}
