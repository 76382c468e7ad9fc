"""Two-link IK/FK, the body, the path and the profile primitives."""

import math

import numpy as np
import pytest

from footfall.core.body import Body
from footfall.core.ik import ankle_angle, leg_fk, leg_ik
from footfall.core.path import Path2D
from footfall.core.profile import GroundProfile


def test_ik_then_fk_reproduces_reachable_ankles():
    rng = np.random.default_rng(1)
    body = Body()
    hip = rng.uniform(-1, 1, size=(2000, 2))
    r = rng.uniform(0.05, body.leg_m, size=2000)
    a = rng.uniform(-np.pi, np.pi, size=2000)
    ankle = hip + np.stack([r * np.sin(a), -r * np.cos(a)], axis=-1)
    hip_rad, knee_rad, ok = leg_ik(hip, ankle, thigh_m=body.thigh_m, shank_m=body.shank_m)
    assert ok.all()
    assert (knee_rad >= 0).all() and (knee_rad <= np.pi).all()
    knee, ankle_fk = leg_fk(hip, hip_rad, knee_rad, thigh_m=body.thigh_m, shank_m=body.shank_m)
    np.testing.assert_allclose(ankle_fk, ankle, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(knee - hip, axis=-1), body.thigh_m, atol=1e-12)


def test_ik_knee_bends_forward_and_flags_overreach():
    body = Body()
    hip_rad, knee_rad, ok = leg_ik([0.0, 0.8], [0.0, 0.0], thigh_m=body.thigh_m, shank_m=body.shank_m)
    knee, _ = leg_fk([0.0, 0.8], hip_rad, knee_rad, thigh_m=body.thigh_m, shank_m=body.shank_m)
    assert ok and knee_rad > 0 and knee[0] > 0.0
    _, knee_far, ok_far = leg_ik([0.0, 2.0], [0.0, 0.0], thigh_m=body.thigh_m, shank_m=body.shank_m)
    assert not ok_far and knee_far == pytest.approx(0.0, abs=1e-5)


def test_ankle_angle_sign_convention():
    # late stance: shank leaning forward over a flat foot is dorsiflexion (+)
    assert ankle_angle(0.0, math.radians(-20), 0.0) > 0


def test_body_scaling_and_validation():
    tall = Body.scaled(2.0)
    assert tall.thigh_m == pytest.approx(0.43 * 2.0 / 1.75)
    assert tall.knee_max_rad == Body().knee_max_rad
    with pytest.raises(ValueError, match="thigh_m"):
        Body(thigh_m=-1.0)
    with pytest.raises(ValueError, match="height_m"):
        Body.scaled(float("nan"))


def test_path_arc_length_and_headings():
    path = Path2D([[0, 0], [4, 0], [4, 2]])
    assert path.length_m == pytest.approx(6.0)
    np.testing.assert_allclose(path.point_at([1.0, 5.0]), [[1, 0], [4, 1]])
    np.testing.assert_allclose(path.heading_changes_rad(), [np.pi / 2])
    with pytest.raises(ValueError, match="coincide"):
        Path2D([[0, 0], [0, 0]])


def test_profile_height_risers_and_penetration():
    prof = GroundProfile([[0, 0], [1, 0], [1, 0.17], [2, 0.17]])
    np.testing.assert_allclose(prof.height_at([0.5, 1.0, 1.5, 5.0]), [0, 0.17, 0.17, 0.17])
    assert prof.height_max_at(1.0) == pytest.approx(0.17)
    np.testing.assert_allclose(prof.risers(), [[1.0, 0.0, 0.17]])
    depth = prof.penetration_m([[0.5, -0.01], [1.0, 0.1], [1.2, 0.10], [0.5, 0.3]])
    np.testing.assert_allclose(depth, [0.01, 0.0, 0.07, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="decreases"):
        GroundProfile([[0, 0], [1, 0], [0.5, 0]])
    with pytest.raises(ValueError, match="not finite"):
        GroundProfile([[0, 0], [1, float("nan")]])
