# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.400-200kmh-erri_high-s106
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 106
adhesion: {base: 0.4}
track: {irregularity: erri_high}
