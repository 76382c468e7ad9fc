name: gap_wide
description: >-
  A ditch 1.2 m wide and 1 m deep 2 m ahead. Crossing it needs an ankle-to-ankle step of at
  least 1.2 + 0.22 + 0.045 = 1.465 m, far beyond the longest 0.90 m step, and the bottom is
  too deep to step into: the planner must end `infeasible` before the gap.
profile:
  pieces:
    - flat: 2.0
    - gap: {run_m: 1.2, depth_m: 1.0}
    - flat: 2.0
