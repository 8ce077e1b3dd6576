# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.300-160kmh-erri_low-s111
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 111
adhesion: {base: 0.3}
track: {irregularity: erri_low}
