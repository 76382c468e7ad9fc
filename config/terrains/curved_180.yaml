name: curved_180
description: >-
  Level ground along a U-turn: 3 m straight along +x, a 180 degree turn of radius 1 m
  (12 legs of 15 degrees), and back along -x (paper section 5.4, curved paths). The profile
  is the ground along the path's arc length.
profile:
  pieces:
    - flat: 9.5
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
    - [3.9659, 1.2588]
    - [3.866, 1.5]
    - [3.7071, 1.7071]
    - [3.5, 1.866]
    - [3.2588, 1.9659]
    - [3.0, 2.0]
    - [-0.5, 2.0]
