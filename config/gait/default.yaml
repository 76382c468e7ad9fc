# Gait generation settings (footfall/core/gait.py GaitParams).  Angles may be given in degrees
# with a _deg suffix instead of _rad.  Table 1 (reconstruction.md section 6): fractions of one
# step for K1->K2 (t1), K2->K3 (t2, double support), K3->K1' (t3); the up/down rows apply in full
# at a rise of full_rise_m and are blended from the flat row below that.
fps: 60.0
step_time_s: 0.5              # ~120 steps/min, the cadence of Eq. 1
flat: {t1: 0.54, t2: 0.20, t3: 0.26}
up: {t1: 0.45, t2: 0.32, t3: 0.23, step_time_factor: 1.15}
down: {t1: 0.49, t2: 0.27, t3: 0.24, step_time_factor: 0.95}
full_rise_m: 0.17
turn_threshold_deg: 45.0      # larger heading changes are split over several steps (Fig. 8)
pelvic_tilt_deg: 7.0          # the pelvis's constant forward tilt (sacroiliac); hip angles are thigh - pelvis
start_time_s: 0.35
heel_strike_fraction: 0.5     # pelvis at K2, from the back ankle toward the front one
toe_off_fraction: 0.65        # ... at K3
knee_heel_strike_deg: 4.5
heel_strike_ankle_deg: -5.0   # front ankle at heel strike: the foot lands heel first, toe up, ...
heel_strike_pitch_max_deg: 25.0   # ... by at most this, and comes down about its heel in double support
heel_rocker_rise_m: 0.05      # ... on landings about level with the lift-off (none from this rise: stairs)
knee_loading_deg: 17.0
knee_midstance_deg: 8.0
knee_standing_deg: 4.0
toe_off_ankle_deg: -20.0      # back ankle at toe-off; the foot rolls about its ball, the toes bend up
knee_step_down_deg: 22.0      # front knee at K2 after a long swing descent (a step down, an obstacle)
bent_landing_from_m: 0.10     # ... from this drop of the swing curve (top - landing ankle)
bent_landing_span_m: 0.30     # ... fully bent this much further down
knee_lift_min_deg: 11.0       # a lifting leg is hurried along its curve to keep this knee
swing_toe_down_deg: 15.0      # swing toe at most this far below its landing pitch (softly)
knee_swing_min_deg: 30.0      # terminal swing: the foot waits on its curve while the knee would pass this
knee_swing_peak_deg: 63.0     # mid-swing (K1): the swing ankle is raised until the knee bends this far
knee_lift_end: 0.6            # ... and that lift is gone by this share of the way from K1 to the landing
toe_straight_b: 0.55          # the swing's toes, bent at toe-off, are straight again by this Bezier t
# Level-ground push-off (terminal stance: stance hip extends to about -19 deg; docs/gait.md
# "Push-off"); blended out by the level weight on rises, slopes and turns.
level_push_off:
  k2_fraction: 0.58         # pelvis at K2 this share from the back ankle toward the front one (0..1)
  back_knee_deg: 8.0        # back knee at K2 at least this bent, heel already up (deg)
  heel_rise_t1: 1.0         # the heel rises over at most this last share of T1 (0..1)
  roll_exponent: 2.0        # terminal-stance roll ~ u**this: a late heel rise that starts slowly
  t2_exponent: 1.3          # double-support roll ~ u**this: starts slower than it ends
  # ... a back heel well up at K2 goes on at an even pace (the knee about 40 deg at toe-off):
  k3_fraction: 0.78         # pelvis at K3 this share from the back ankle toward the front one (0..1)
  k3_t2_exponent: 1.0       # ... and the double-support roll ~ u**this
  k3_roll_from_deg: 8.0     # ... from this back-foot roll at K2 (deg; below it: the two above)
  k3_roll_full_deg: 14.0    # ... fully from this one (smoothly between)
  margin_deg: 2.0           # stance ankle kept this far inside its dorsiflexion limit (deg)
  knee_speed_share: 0.8     # stance knee kept below this share of the joint speed limit (0..1)
  rise_m: 0.03              # level weight 0 from this height difference of the two ankles (m)
  pitch_deg: 4.0            # ... or from this ground slope under either foot (deg)
  yaw_deg: 30.0             # ... or from this heading difference of the feet, a turn (deg)
  end_exponent: 0.7         # walk's end: the raised back heel comes down ~ u**this (sooner than linear)
  end_split: 0.8            # ... while the pelvis goes this share of the end's eased arc (0..1)
  end_heel_t2: 2.0          # ... in this many double-support times (T2 durations)
