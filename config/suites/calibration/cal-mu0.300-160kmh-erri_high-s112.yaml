# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.300-160kmh-erri_high-s112
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 112
adhesion: {base: 0.3}
track: {irregularity: erri_high}
