name: fig10b
description: >-
  Fig. 10(b)-style mix: a 12 degree slope up 2 m, a 0.8 m landing, four 18 cm stairs down
  with 32 cm treads, then a 6 degree slope down 1.5 m. Paper Table 2: 69 ms per step.
profile:
  pieces:
    - flat: 1.5
    - slope: {run_m: 2.0, angle_deg: 12}
    - flat: 0.8
    - stairs: {count: 4, rise_m: -0.18, run_m: 0.32}
    - flat: 0.6
    - slope: {run_m: 1.5, angle_deg: -6}
    - flat: 1.5
