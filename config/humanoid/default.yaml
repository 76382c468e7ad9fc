name: default
description: >-
  The H-Anim default figure, a 1.75 m adult (Winter's anthropometry; reconstruction.md
  sections 8 and 9). Lengths follow height_m; any length written here overrides the scaled one.
height_m: 1.75
# Scaled from height_m (values at 1.75 m): thigh_m 0.43, shank_m 0.43, ankle_height_m 0.07,
# heel_m 0.045 (ankle to heel), ball_m 0.15 (ankle to the ball of the foot, the toe joint),
# toe_m 0.22 (ankle to toe tip), hip_width_m 0.19.
thigh_mass_fraction: 0.100
shank_mass_fraction: 0.0465
foot_mass_fraction: 0.0145
hip_min_deg: -30
hip_max_deg: 100
knee_min_deg: 0
knee_max_deg: 120
ankle_min_deg: -40
ankle_max_deg: 25
toe_min_deg: -30
toe_max_deg: 70
joint_speed_max_rad_s: 15.0
