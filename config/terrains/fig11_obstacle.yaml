name: fig11_obstacle
description: >-
  Fig. 11: a low obstacle, 5 cm high and 40 cm long, 2 m ahead on level ground. It is long
  enough to step onto (a fixed 0.6 m stride from 0.3 m lands its ankle at 2.1 m, sole
  2.055-2.32 m, on top of the box), but an efficient plan strides over it.
profile:
  pieces:
    - flat: 2.0
    - box: {run_m: 0.40, height_m: 0.05}
    - flat: 2.0
