# Smooth track with a single 5 mm lateral step at 200 km/h, mu = 0.072 (the paper's verification input, Fig. 2).
# Paper cases: Hubbard et al. (RSSB T959); dry mu 0.56, low 0.072, very low 0.038, 200 km/h line speed.
name: step5mm-low
description: smooth track, single 5 mm lateral step at 200 km/h, mu 0.072
duration: 12.0
speed: 55.556            # 200 km/h
seed: 5
adhesion: {base: 0.072}
track:
  irregularity: none
  lateral_step: {at: 250.0, size: 0.005}   # reached by wheelset 1 about 4.3 s into the run
