name: downhill
description: >-
  A 10 degree decline 3 m long (0.53 m descent) between 1.5 m of level ground each side.
  Paper Table 2: 13 ms per step.
profile:
  pieces:
    - flat: 1.5
    - slope: {run_m: 3.0, angle_deg: -10}
    - flat: 1.5
