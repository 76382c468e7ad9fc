name: wall_60cm
description: >-
  A 60 cm wall 2 m ahead: above the 40 cm limit of a legal step (and of Eq. 2's fit), so the
  planner must end `infeasible` at the wall, quickly and cleanly.
profile:
  pieces:
    - flat: 2.0
    - riser: 0.60
    - flat: 2.0
