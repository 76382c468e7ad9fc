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
start_time_s: 0.35
heel_strike_fraction: 0.5     # pelvis at K2, from the back ankle toward the front one
toe_off_fraction: 0.7         # ... at K3
knee_heel_strike_deg: 3.0
knee_loading_deg: 17.0
knee_midstance_deg: 8.0
knee_standing_deg: 4.0
toe_off_ankle_deg: -16.0
knee_step_down_deg: 22.0      # front knee at K2 after a long swing descent (a step down, an obstacle)
bent_landing_from_m: 0.10     # ... from this drop of the swing curve (top - landing ankle)
bent_landing_span_m: 0.30     # ... fully bent this much further down
knee_lift_min_deg: 11.0       # a lifting leg is hurried along its curve to keep this knee
swing_toe_down_deg: 15.0      # swing toe at most this far below its landing pitch (softly)
knee_swing_min_deg: 30.0      # terminal swing: the foot waits on its curve while the knee would pass this
