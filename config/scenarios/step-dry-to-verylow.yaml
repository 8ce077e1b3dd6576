# Step change dry -> mu 0.038 halfway along a 60 s irregular-track run (paper: estimate follows in ~5 s).
# Paper cases: Hubbard et al. (RSSB T959); dry mu 0.56, low 0.072, very low 0.038, 200 km/h line speed.
name: step-dry-to-verylow
description: ERRI-low track at 200 km/h, mu 0.56 then 0.038 from 1667 m (t ~ 30 s for the body centre)
duration: 60.0
speed: 55.556
seed: 22
adhesion:
  base: 0.56
  steps: [{at: 1667.0, mu: 0.038}]
track: {irregularity: erri_low}
