"""Key-frame poses of one step (paper §5.1; reconstruction.md §4), vectorised over steps.

A step moves the swing foot from its lift-off ankle position ``a0`` past the stance ankle
``a1`` to the landing ankle ``a2`` (each (n, 2) ``(s, z)`` of the ankle joint, metres).  Its
frames are, in order:

* K0 = the previous step's K3: double support on ``a0`` (back) and ``a1`` (front), pelvis at
  ``toe_off_fraction`` of the way from back to front: the swing foot is about to leave;
* K1: mid-swing, the pelvis above the stance ankle, the stance leg at ``reach_fraction`` of full
  reach (its knee slightly flexed), the swing foot passing (its pose comes from the Bezier);
* K2: heel strike, double support on ``a1`` (back) and ``a2`` (front), pelvis at
  ``heel_strike_fraction``;
* K3: toe-off of the stance foot, double support on ``a1``/``a2`` at ``toe_off_fraction``.

In double support the pelvis height is the largest that keeps both legs within
``reach_fraction`` of full reach: ``z = min_i(z_i + sqrt(L^2 - (s - s_i)^2))`` (reconstruction §4).
Both hips sit at the pelvis point in the sagittal plane (the lateral hip offset is ignored).
"""

from __future__ import annotations

import numpy as np

from footfall.core.body import Body
from footfall.core.ik import leg_ik


def double_support_pelvis_sz(back_sz: np.ndarray, front_sz: np.ndarray, *, fraction: float | np.ndarray,
                             reach_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis (n, 2) for ankles ``back_sz``/``front_sz`` (n, 2), and (n,) bool: both within reach.

    ``fraction`` (scalar or (n,)): where the pelvis is from the back ankle to the front one."""
    s = back_sz[:, 0] + fraction * (front_sz[:, 0] - back_sz[:, 0])
    dx_back = s - back_sz[:, 0]
    dx_front = s - front_sz[:, 0]
    ok = (np.abs(dx_back) < reach_m) & (np.abs(dx_front) < reach_m)
    z_back = back_sz[:, 1] + np.sqrt(np.maximum(reach_m**2 - dx_back**2, 0.0))
    z_front = front_sz[:, 1] + np.sqrt(np.maximum(reach_m**2 - dx_front**2, 0.0))
    return _pair(s, np.minimum(z_back, z_front)), ok


def key_pelvis_sz(a0: np.ndarray, a1: np.ndarray, a2: np.ndarray, *, body: Body, reach_fraction: float,
                  heel_strike_fraction: float, toe_off_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis at K0, K1, K2, K3: (n, 4, 2) metres, and (n,) bool: every double support reachable."""
    reach = reach_fraction * body.leg_m
    n = len(a0)
    # K0, K2, K3 in one call: (back, front, fraction) = (a0, a1, toe-off), (a1, a2, heel strike), (a1, a2, toe-off)
    back = np.concatenate([a0, a1, a1])
    front = np.concatenate([a1, a2, a2])
    fraction = np.repeat([toe_off_fraction, heel_strike_fraction, toe_off_fraction], n)
    k023, ok = double_support_pelvis_sz(back, front, fraction=fraction, reach_m=reach)
    out = np.empty((n, 4, 2))
    out[:, 0], out[:, 2], out[:, 3] = k023[:n], k023[n:2 * n], k023[2 * n:]
    out[:, 1, 0] = a1[:, 0]
    out[:, 1, 1] = a1[:, 1] + reach
    return out, ok[:n] & ok[n:2 * n] & ok[2 * n:]


def legs_within_limits(hip_rad: np.ndarray, knee_rad: np.ndarray, reachable: np.ndarray, *,
                       body: Body, tolerance_rad: float = 1e-9) -> np.ndarray:
    """Elementwise: reachable and hip/knee within the Body's joint limits (not narrow walking ranges)."""
    return (reachable
            & (hip_rad >= body.hip_min_rad - tolerance_rad) & (hip_rad <= body.hip_max_rad + tolerance_rad)
            & (knee_rad >= body.knee_min_rad - tolerance_rad) & (knee_rad <= body.knee_max_rad + tolerance_rad))


def stance_leg_angles(pelvis_sz: np.ndarray, a1: np.ndarray, *, body: Body):
    """Stance leg hip/knee (rad) at K0..K3 and reachability: three (n, 4) arrays."""
    ankle = np.broadcast_to(a1[:, None, :], pelvis_sz.shape)
    return leg_ik(pelvis_sz, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)


def rotation_amount_rad(angles_rad: np.ndarray) -> np.ndarray:
    """Total rotation along the last axis, ``sum |diff|`` (rad): the delta-theta of Eq. 3."""
    a = np.asarray(angles_rad)
    return np.abs(a[..., 1:] - a[..., :-1]).sum(axis=-1)       # np.diff without its Python overhead


def _pair(s: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Stack s and z into (..., 2) (cheaper than ``np.stack`` for small arrays)."""
    out = np.empty(np.shape(s) + (2,))
    out[..., 0] = s
    out[..., 1] = z
    return out
