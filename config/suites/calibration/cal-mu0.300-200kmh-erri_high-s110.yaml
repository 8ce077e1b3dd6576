# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.300-200kmh-erri_high-s110
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 110
adhesion: {base: 0.3}
track: {irregularity: erri_high}
