# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.050-140kmh-erri_low-s135
description: calibration run at constant mu
duration: 40.0
speed: 38.889
seed: 135
adhesion: {base: 0.05}
track: {irregularity: erri_low}
