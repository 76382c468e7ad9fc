"""The standing poses that start and end a walk, many walks at once (paper §5.1).

The start row S (standing -> the first lift-off) and the standing pose the walk ends in, with
the back heel as far up as a split stance across a rise needs, are per walk; a crowd
(footfall/core/gait_tables_many.py) makes them for all its walks in one call of each, and one
walk's build (``gait_keys.build_table``) goes through the same code with one walk, so the two
agree bit for bit: the operations are elementwise the same whatever the number of walks.
"""

from __future__ import annotations

import math

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys_pushoff import _heel_strike_rolls
from footfall.core.gait_table import EASE_SMOOTH, Placement, _fixed_leg, _row
from footfall.core.gait_table_steps import _height_for as _heights_for
from footfall.core.ik import leg_ik

__all__ = ["_end_pose", "_end_poses", "_standing", "_standings", "_start_row", "_start_rows"]


def _end_pose(land: Placement, stance: Placement, body: Body, params, d_stand: float) -> tuple[np.ndarray, float]:
    """The standing pose that ends the walk and the back foot's pitch in it: standing in a split
    stance across a rise, the flat back ankle may be out of range; that heel then stays as far
    up as it needs (``_end_poses`` of one walk)."""
    poses, pitches = _end_poses([land], [stance], body, params, d_stand)
    return poses[0], pitches[0]


def _end_poses(lands: list, stances: list, body: Body, params, d_stand: float) -> tuple[np.ndarray, list]:
    """``_end_pose`` of many walks' last steps (their landing and stance Placements) at once: the
    poses (m, 2) and the back feet's pitches (m floats), elementwise the same operations."""
    sb = np.array([p.ankle_sz(body) for p in stances], dtype=np.float64).reshape(-1, 2)
    end_pose = _standings(np.array([p.ankle_sz(body) for p in lands], dtype=np.float64).reshape(-1, 2), sb, d_stand)
    final_pitch = [p.pitch for p in stances]
    hip_e, knee_e, _ = leg_ik(end_pose, sb, thigh_m=body.thigh_m, shank_m=body.shank_m)
    pitch = np.array(final_pitch, dtype=np.float64)
    toe_z = np.array([p.toe_sz(body)[1] for p in stances], dtype=np.float64)
    touch = toe_z - np.array([p.toe_ground_z for p in stances]) - np.array([p.seat_lift for p in stances]) <= 5e-4
    rolls = np.nonzero((pitch - (hip_e - knee_e) > body.ankle_max_rad - math.radians(3.0)) & touch)[0]
    if len(rolls):
        rolled = _heel_strike_rolls(end_pose[rolls], [stances[k] for k in rolls.tolist()], body, params, pitch[rolls])
        for k, value in zip(rolls.tolist(), rolled.tolist()):
            final_pitch[k] = value
    return end_pose, final_pitch


def _start_row(rows: list, current: dict, side_all: list, steps, body: Body, params, d_stand: float):
    """S: standing -> the first lift-off (the lifted foot leaves flat: there is no push-off yet).

    Appends the row; returns the time, K3 pose, pelvis yaw and the lifted foot's pitch, ankle
    and ankle angle at lift-off (``_start_rows`` of one walk)."""
    start_rows, states = _start_rows([current], [side_all[2]], np.array([float(steps[0].s_m)]), body, params, d_stand)
    rows += start_rows
    return states[0]


def _start_rows(currents: list, first_sides: list, first_s: np.ndarray, body: Body, params,
                d_stand: float) -> tuple[list, list]:
    """``_start_row`` of many walks at once, each standing on ``currents[w]`` ({1: left, -1:
    right} Placements), its first step of side ``first_sides[w]`` to ``first_s[w]`` (m,):
    their rows and states, elementwise the same operations."""
    c0 = [cur[-sd] for cur, sd in zip(currents, first_sides)]             # the standing foot
    a0 = [cur[sd] for cur, sd in zip(currents, first_sides)]              # the lifted one
    stand = _standings(np.array([cur[1].ankle_sz(body) for cur in currents], dtype=np.float64).reshape(-1, 2),
                       np.array([cur[-1].ankle_sz(body) for cur in currents], dtype=np.float64).reshape(-1, 2),
                       d_stand)
    c_ankle = np.array([p.ankle_sz(body) for p in c0], dtype=np.float64).reshape(-1, 2)
    a_ankle = np.array([p.ankle_sz(body) for p in a0], dtype=np.float64).reshape(-1, 2)
    c_s = np.array([p.s for p in c0], dtype=np.float64)
    k3 = np.empty((len(currents), 2))
    k3[:, 0] = c_s + 0.12 * (first_s - c_s)
    k3[:, 1] = np.minimum(_heights_for(c_ankle, k3[:, 0], d_stand), _heights_for(a_ankle, k3[:, 0], d_stand))
    hip0, knee0, _ = leg_ik(k3, a_ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    angle = (np.array([p.pitch for p in a0], dtype=np.float64) - (hip0 - knee0)).tolist()
    rows, states = [], []
    for w, (c, a, sd) in enumerate(zip(c0, a0, first_sides)):
        yaw = 0.5 * (a.yaw + c.yaw)
        rows.append(_row(0.0, params.start_time_s, EASE_SMOOTH, 2, 0, c_ankle[w], stand[w], k3[w], (yaw, yaw),
                         {sd: _fixed_leg(a, body), -sd: _fixed_leg(c, body)}, body=body))
        states.append((params.start_time_s, k3[w], yaw, a.pitch, a_ankle[w], angle[w]))
    return rows, states


def _standing(a: Placement, b: Placement, body: Body, radius: float) -> np.ndarray:
    return _standings(a.ankle_sz(body)[None], b.ankle_sz(body)[None], radius)[0]


def _standings(sa: np.ndarray, sb: np.ndarray, radius: float) -> np.ndarray:
    """Standing pelvis poses (m, 2) over ankles ``sa``, ``sb`` (m, 2): midway, as high as both
    legs reach with the hip-ankle distance ``radius``."""
    out = np.empty((len(sa), 2))
    out[:, 0] = 0.5 * (sa[:, 0] + sb[:, 0])
    out[:, 1] = np.minimum(_heights_for(sa, out[:, 0], radius), _heights_for(sb, out[:, 0], radius))
    return out
