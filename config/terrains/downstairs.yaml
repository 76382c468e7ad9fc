name: downstairs
description: >-
  Six 17 cm stairs down with 30 cm treads (1.02 m descent), 1.5 m level before and 2 m after.
  The mirror of upstairs; paper Table 2: 103 ms per step, its slowest case.
profile:
  pieces:
    - flat: 1.5
    - stairs: {count: 6, rise_m: -0.17, run_m: 0.30}
    - flat: 2.0
