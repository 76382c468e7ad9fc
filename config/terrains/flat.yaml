name: flat
description: >-
  8 m of level ground. The baseline of the paper's Table 2 (15 ms per step) and of Fig. 2:
  the planner should settle near the most efficient step, about 0.6 m.
profile:
  pieces:
    - flat: 8.0
