name: demo_course
description: >-
  The `make demo` course: four 17 cm stairs up (30 cm treads), a 90 degree left turn of
  radius 1 m on the landing, a 10 degree slope down 2 m, then Fig. 11's 5 cm x 40 cm
  obstacle on level ground to stride over.
profile:
  pieces:
    - flat: 1.5
    - stairs: {count: 4, rise_m: 0.17, run_m: 0.30}
    - flat: 2.0
    - slope: {run_m: 2.0, angle_deg: -10}
    - flat: 1.5
    - box: {run_m: 0.40, height_m: 0.05}
    - flat: 1.8
path:
  waypoints:
    - [0.0, 0.0]
    - [3.0, 0.0]
    - [3.2588, 0.0341]
    - [3.5, 0.134]
    - [3.7071, 0.2929]
    - [3.866, 0.5]
    - [3.9659, 0.7412]
    - [4.0, 1.0]
    - [4.0, 7.0]
