# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.100-200kmh-erri_high-s118
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 118
adhesion: {base: 0.1}
track: {irregularity: erri_high}
