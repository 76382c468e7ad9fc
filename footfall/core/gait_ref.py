"""The numpy reference of the phase-table evaluation: pelvis arcs, feet, 3-D two-link IK (paper §5.1).

footfall/core/gait_eval.py runs the same arithmetic compiled (gait_jit.py) and is what the library
uses; this module is the readable statement of it, and tests compare the two on every scenario.

Everything is vectorised over frames.  Per frame: the phase row and its local time ``u`` in
[0, 1]; the pelvis on its arc about the stance ankle, lowered where the interpolation would
overstretch a leg (reconstruction §4: "lower the pelvis or reject"; here a smooth per-phase
correction computed once per table from ``lowering_samples`` samples); each foot planted,
rolling about its ball (the toes on the ground), or on its swing Bezier; then each leg by two-link IK in the plane that
contains the hip, the ankle and the foot's forward axis (footfall/core/skeleton.py).
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.gait_keys import FIXED, SWING, PhaseTable, rotate_sz
from footfall.core.ik import leg_ik
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile
from footfall.core.skeleton import foot_points, leg_axes, yaw_quaternion_wxyz

# The swing's and the lift's reference (split out by idea), under the names the tests and the
# kernels' comments use: gait_ref is the reference's one namespace.
from footfall.core.gait_ref_lift import (LIFT_B_JUMP_HI, LIFT_B_JUMP_LO, LIFT_EDGE_M, LIFT_NEED_HI_M,  # noqa: F401
                                         LIFT_NEED_LO_M, LIFT_SIN_HI, LIFT_SIN_LO, _ball_offset,
                                         _bent_sole_lift_inside_m, _crossings, _lift_ratio, _sole_lift_inside_m,
                                         _sole_lift_m, _sole_offsets, _swing_bend, _swing_lifts, _swing_pitch,
                                         _timing_jumps)
from footfall.core.gait_ref_swing import (REACH_ITERATIONS, REACH_PROBE, REACH_TOL_B, REACH_TOL_M,  # noqa: F401
                                          _ease, _false_position, _reach_beside, _reach_limited, _reach_root,
                                          _reach_secant, _smooth, _swing_ankle_rows, _swing_pose, _swing_pose_rows,
                                          _SwingRows)


def _feet(table: PhaseTable, seg: np.ndarray, ue: np.ndarray, u: np.ndarray, *, profile: GroundProfile,
          body: Body, params, hips: np.ndarray | None = None):
    """Per leg (n, 2): ankle xyz (n, 2, 3), foot yaw, foot pitch, planted flag."""
    n = len(seg)
    ankle = np.empty((n, 2, 3))
    yaw = np.empty((n, 2))
    pitch = np.empty((n, 2))
    planted = np.zeros((n, 2), dtype=bool)
    swinging = np.zeros((n, 2), dtype=bool)
    sagittal = np.zeros((n, 2, 2))
    swing_b = np.zeros((n, 2))
    h, ball_m = body.ankle_height_m, body.ball_m
    swings = []
    for leg in (0, 1):
        mode = table.mode[seg, leg]
        fixed = np.nonzero(mode == FIXED)[0]
        if len(fixed):
            r = seg[fixed]
            p0, p1, u0 = table.pitch0[r, leg], table.pitch1[r, leg], table.roll_u0[r, leg]
            # Push-off roll: pitch ~ progress ** roll_exponent, so the nearly straight back knee
            # (whose flexion goes as the square root of the leg's shortening) bends steadily.
            local = np.clip((u[fixed] - u0) / np.maximum(1.0 - u0, 1e-9), 0.0, 1.0)
            progress = local ** table.roll_exp[r, leg]
            p = p0 + progress * (p1 - p0)
            # The rear foot turns about the ball of the foot, the toes staying on the ground
            # (push-off), or about its heel, the toes turning with it (after heel strike).
            tp = table.toe_pitch[r, leg]
            heel_pivot = table.heel_pivot[r, leg] != 0.0
            x_p = np.where(heel_pivot, -body.heel_m, ball_m)
            arm = body.toe_m - x_p                 # toe tip to the pivot, along the placed sole
            piv_s = table.toe_sz[r, leg, 0] - arm * np.cos(tp)
            piv_z = table.toe_sz[r, leg, 1] - arm * np.sin(tp)
            dx, dz = rotate_sz(x_p, -h, p)
            a_s = piv_s - dx
            fy = table.foot_yaw[r, leg]
            f = np.stack([np.cos(fy), np.sin(fy)], axis=-1)
            ankle[fixed, leg, :2] = table.place_xy[r, leg] + (a_s - table.place_s[r, leg])[:, None] * f
            ankle[fixed, leg, 2] = piv_z - dz
            yaw[fixed, leg], pitch[fixed, leg] = fy, p
            planted[fixed, leg] = True          # flat, or pivoting on its fixed ball and toes: never sliding
        swing = np.nonzero(mode == SWING)[0]
        if len(swing):
            swings.append((swing, np.full(len(swing), leg)))
    if swings:
        # Both legs' swings in one pass (every step is per frame and leg; the reach search's
        # many small passes cost per call, not per frame).
        swing, legs = (np.concatenate(x) for x in zip(*swings))
        r = seg[swing]
        b01 = table.b01[r, legs]
        # Swing time tau in [0, 1] over T3 + T1; the Bezier parameter eases out of lift-off
        # and into the landing (smoothstep), so a nearly straight leg never has to fold or
        # unfold at once (knee flexion changes as 1/sin(knee/2) times the leg's shortening).
        tau = b01[:, 0] + ue[swing] * (b01[:, 1] - b01[:, 0])
        b = tau * tau * (3.0 - 2.0 * tau)
        if hips is not None:
            b = _reach_limited(table, r, legs, b, b01, hips[swing, legs], body, params, tau)
        a3, fy, p, a_sz = _swing_pose(table, r, legs, b, params)
        ankle[swing, legs] = a3
        yaw[swing, legs], pitch[swing, legs] = fy, p
        swinging[swing, legs] = True
        sagittal[swing, legs] = a_sz
        swing_b[swing, legs] = b
    return ankle, yaw, pitch, planted, swinging, sagittal, swing_b


def _pelvis(table: PhaseTable, seg: np.ndarray, ue: np.ndarray, *, path: Path2D, body: Body, lowered: bool):
    th = table.th[seg, 0] + ue * (table.th[seg, 1] - table.th[seg, 0])
    knee = table.r[seg, 0] + ue * (table.r[seg, 1] - table.r[seg, 0])     # pivot leg's knee (rad)
    r = np.sqrt(body.thigh_m**2 + body.shank_m**2 + 2 * body.thigh_m * body.shank_m * np.cos(knee))
    s = table.pivot[seg, 0] + r * np.sin(th)
    z = table.pivot[seg, 1] + r * np.cos(th)
    if lowered:
        k = table.lower[seg]
        z = z - (k[:, 0] * (1.0 - ue) + k[:, 1] * ue + k[:, 2] * np.sin(np.pi * ue))
    yaw = table.yaw[seg, 0] + ue * (table.yaw[seg, 1] - table.yaw[seg, 0])
    xy = path.point_at(s)
    return np.column_stack([xy, z]), yaw


def _hips(pelvis: np.ndarray, yaw: np.ndarray, half: float) -> np.ndarray:
    left = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros_like(yaw)], axis=-1)
    return np.stack([pelvis + half * left, pelvis - half * left], axis=1)      # (n, 2, 3)


def _deficit_m(hips: np.ndarray, ankle: np.ndarray, reach: float) -> np.ndarray:
    """How much lower each hip must be for its ankle to be within ``reach``: (n, 2)."""
    d = ankle - hips
    horiz2 = d[..., 0] ** 2 + d[..., 1] ** 2
    drop = -d[..., 2]
    return drop - np.sqrt(np.maximum(reach * reach - horiz2, 0.0))


def prepare(table: PhaseTable, *, profile: GroundProfile, path: Path2D, body: Body, params) -> None:
    """Fill ``table.lower``: per phase, key-frame lowering at both ends and a mid-phase bump.

    Incremental: rows prepared before (a stream's table extended by a step) are kept; a row's
    start lowering is the previous row's end lowering, so rows depend only on rows before them.
    """
    m0, m, k = table.prepared_rows, len(table), params.lowering_samples
    if m0 >= m:
        return
    rows = np.arange(m0, m)
    u = np.tile(np.linspace(0.0, 1.0, k), len(rows))
    seg = np.repeat(rows, k)
    ue = _ease(u, table.ease[seg])
    pelvis, yaw = _pelvis(table, seg, ue, path=path, body=body, lowered=False)
    hips = _hips(pelvis, yaw, 0.5 * body.hip_width_m)
    ankle, foot_yaw, _, _, _, sagittal, swing_b = _feet(table, seg, ue, u, profile=profile, body=body,
                                                         params=params, hips=hips)
    deficit = _deficit_m(hips, ankle, body.leg_m - params.reach_margin_m).max(axis=1).reshape(len(rows), k)
    deficit = np.where(deficit > 0.0, deficit + 1e-4, 0.0)
    ue = ue.reshape(len(rows), k)
    lower = np.zeros((len(rows), 3))
    lower[:, 1] = deficit[:, -1]
    lower[1:, 0] = deficit[:-1, -1]
    lower[0, 0] = table.end_deficit[m0 - 1] if m0 > 0 else deficit[0, 0]
    lin = lower[:, 0, None] * (1.0 - ue) + lower[:, 1, None] * ue
    bump = np.sin(np.pi * ue[:, 1:-1])
    lower[:, 2] = np.maximum(((deficit[:, 1:-1] - lin[:, 1:-1]) / np.maximum(bump, 1e-3)).max(axis=1), 0.0)
    table.lower[m0:] = lower
    _swing_lifts(table, seg, u, hips, (ankle, foot_yaw, sagittal, swing_b), profile=profile, body=body,
                 params=params)
    table.end_deficit[m0:] = deficit[:, -1]
    table.prepared_rows = m


def evaluate(table: PhaseTable, frame_index: np.ndarray, *, profile: GroundProfile, path: Path2D, body: Body,
             params):
    """Frames (footfall.core.gait.Frames) at ``t = frame_index / fps``."""
    from footfall.core.gait import Frames          # the data type lives with the public API

    prepare(table, profile=profile, path=path, body=body, params=params)
    t = np.asarray(frame_index, dtype=np.float64) / params.fps
    seg = np.clip(np.searchsorted(table.t0, t, side="right") - 1, 0, len(table) - 1)
    u = np.clip((t - table.t0[seg]) / table.dur[seg], 0.0, 1.0)
    ue = _ease(u, table.ease[seg])
    pelvis, pelvis_yaw = _pelvis(table, seg, ue, path=path, body=body, lowered=True)
    hips = _hips(pelvis, pelvis_yaw, 0.5 * body.hip_width_m)
    ankle, foot_yaw, pitch, planted, swinging, sagittal, swing_b = _feet(table, seg, ue, u, profile=profile, body=body,
                                                                params=params, hips=hips)
    n = len(t)
    positions = np.empty((n, 11, 3))
    positions[:, 0] = pelvis
    angles = np.empty((n, 7))
    angles[:, 0] = params.pelvic_tilt_rad       # the sacroiliac; hip angles are from the tilted pelvis
    rotation, adduction, toe_angles = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    for leg in (0, 1):
        fy = foot_yaw[:, leg]
        d = ankle[:, leg] - hips[:, leg]
        c, s = np.cos(fy), np.sin(fy)
        d_u = d[:, 0] * c + d[:, 1] * s
        d_l = -d[:, 0] * s + d[:, 1] * c
        alpha = np.arctan2(d_l, -d[:, 2])
        d_n = np.hypot(d_l, d[:, 2])
        hip_rad, knee_rad, _ = leg_ik(np.zeros((n, 2)), np.stack([d_u, -d_n], axis=-1),
                                      thigh_m=body.thigh_m, shank_m=body.shank_m)
        sw = np.nonzero(swinging[:, leg])[0]
        # The toes: on the ground while the foot is planted (bent as the rear foot rolls about the
        # ball), straightening in the swing.
        bend = np.where(table.heel_pivot[seg, leg] != 0.0, 0.0, table.toe_pitch[seg, leg] - pitch[:, leg])
        if len(sw):
            # The swing foot goes from its toe-off pitch to a neutral ankle over the first part of
            # the swing, then levels onto its landing pitch; always inside the joint
            # range.  It need not follow the planner's foot pose exactly (push-off roll, landing
            # blend), so the ankle is lifted where the sole would touch the ground.
            r, b = seg[sw], swing_b[sw, leg]
            bend[sw] = _swing_bend(table, r, leg, b, params)
            for _ in range(2):
                p = _swing_pitch(table, r, leg, b, hip_rad[sw] - knee_rad[sw], body, params)
                pitch[sw, leg] = p
                a_sz = sagittal[sw, leg]
                hx, hz, tx, tz = _sole_offsets(p, bend[sw], body)
                # Lifted to a clearance of ``swing_clearance_m`` (the ground under a point off a
                # curved path's tangent line differs a little from the sagittal profile).
                m = params.swing_clearance_m
                bx, bz = _ball_offset(p, body)
                lift = _bent_sole_lift_inside_m(profile, np.stack([a_sz[:, 0] + hx, a_sz[:, 1] + hz - m], axis=-1),
                                                np.stack([a_sz[:, 0] + bx, a_sz[:, 1] + bz - m], axis=-1),
                                                np.stack([a_sz[:, 0] + tx, a_sz[:, 1] + tz - m], axis=-1), bend[sw])
                if not (lift > 0).any():
                    break
                ankle[sw, leg, 2] += lift
                sagittal[sw, leg, 1] += lift
                d = ankle[:, leg] - hips[:, leg]
                alpha = np.arctan2(d_l, -d[:, 2])
                d_n = np.hypot(d_l, d[:, 2])
                hip_rad, knee_rad, _ = leg_ik(np.zeros((n, 2)), np.stack([d_u, -d_n], axis=-1),
                                              thigh_m=body.thigh_m, shank_m=body.shank_m)
        f, w = leg_axes(fy, alpha)
        knee = hips[:, leg] + body.thigh_m * (np.sin(hip_rad)[:, None] * f - np.cos(hip_rad)[:, None] * w)
        heel, toe = foot_points(ankle[:, leg], fy, pitch[:, leg], body=body, toe_rad=bend)
        toe_angles[:, leg] = bend
        base = 1 + 5 * leg
        positions[:, base], positions[:, base + 1], positions[:, base + 2] = hips[:, leg], knee, ankle[:, leg]
        positions[:, base + 3], positions[:, base + 4] = heel, toe
        angles[:, 1 + 3 * leg] = hip_rad + params.pelvic_tilt_rad
        angles[:, 2 + 3 * leg] = knee_rad
        angles[:, 3 + 3 * leg] = pitch[:, leg] - (hip_rad - knee_rad)
        rotation[:, leg] = fy - pelvis_yaw
        adduction[:, leg] = alpha
    support = np.where(planted[:, 0] & planted[:, 1], 0,
                       np.where(planted[:, 0], 1, np.where(planted[:, 1], 2, 3))).astype(np.int8)
    pose = np.concatenate([pelvis, yaw_quaternion_wxyz(pelvis_yaw)], axis=1)
    return Frames(t, positions, angles, pose, rotation, adduction, support,
                  table.step[seg].astype(np.int64), table.phase[seg].astype(np.int8), toe_angles)
