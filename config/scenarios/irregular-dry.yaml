# 60 s on statistically representative high-speed track (ERRI B176 low level), mu = 0.56.
# Paper cases: Hubbard et al. (RSSB T959); dry mu 0.56, low 0.072, very low 0.038, 200 km/h line speed.
name: irregular-dry
description: 60 s of ERRI-low lateral irregularity at 200 km/h, constant mu 0.56
duration: 60.0
speed: 55.556
seed: 11
adhesion: {base: 0.56}
track: {irregularity: erri_low}
