name: fig10a
description: >-
  Fig. 10(a)-style mix: four 16 cm stairs up with 28 cm treads (barely longer than the
  26.5 cm foot, so the landing window is 1.5 cm wide), a 0.8 m landing, then an 8 degree
  slope down 2 m. Paper Table 2: 44 ms per step.
profile:
  pieces:
    - flat: 1.5
    - stairs: {count: 4, rise_m: 0.16, run_m: 0.28}
    - flat: 0.8
    - slope: {run_m: 2.0, angle_deg: -8}
    - flat: 1.5
