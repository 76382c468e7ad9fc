name: uphill
description: >-
  A 10 degree incline 3 m long (0.53 m climb) between 1.5 m of level ground each side.
  Paper Table 2: 19 ms per step.
profile:
  pieces:
    - flat: 1.5
    - slope: {run_m: 3.0, angle_deg: 10}
    - flat: 1.5
