# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.038-140kmh-erri_high-s144
description: calibration run at constant mu
duration: 40.0
speed: 38.889
seed: 144
adhesion: {base: 0.038}
track: {irregularity: erri_high}
