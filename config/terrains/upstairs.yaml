name: upstairs
description: >-
  Six 17 cm stairs with 30 cm treads (a common building stair, 1.02 m climb) between 1.5 m of
  level ground before and 2 m after. Paper Table 2: 67 ms per step.
profile:
  pieces:
    - flat: 1.5
    - stairs: {count: 6, rise_m: 0.17, run_m: 0.30}
    - flat: 2.0
