"""The gait's message types (SPEC §2): the skeleton and the animation frames, one by one or
in column blocks (gait/skeleton, gait/frames, gait/frames_batch).

Same rules as footfall.msg.types (frozen keyword-only dataclasses whose fields carry their wire
spec; add fields with defaults at the end and bump ``REVISION``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from footfall.msg.fields import array, f64, frozen_array, i64, items, text
from footfall.msg.header import DEFAULT_HEADER, Header
from footfall.msg.spec import cross_check, register_struct

# Gait phases (paper §5.1, reconstruction §5): T1 = K1->K2 terminal swing, T2 = K2->K3 double
# support, T3 = K3->K1' initial swing; "stand" before the first and after the last step.
PHASES: tuple[str, ...] = ("stand", "T1", "T2", "T3")
SUPPORTS: tuple[str, ...] = ("double", "left", "right")

# The 11 points of a JointFrame, in this order (Skeleton.point_names repeats it on the wire).
POINT_NAMES: tuple[str, ...] = (
    "l_ankle", "r_ankle", "l_heel", "r_heel", "l_toe", "r_toe",
    "l_knee", "r_knee", "l_hip", "r_hip", "pelvis",
)
JOINT_COUNT = 7   # footfall.core.body.JOINT_NAMES
TOE_COUNT = 2     # footfall.core.body.TOE_JOINT_NAMES (left, right)
POINT_COUNT = len(POINT_NAMES)


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class SkeletonMsg:
    """The joint hierarchy (gait/skeleton, latched): H-Anim LOA 1 lower body.

    Revision 2: the toe joints (l/r_metatarsophalangeal, children of the ankles) follow the seven
    joints of JointFrame.joint_angles_rad, in the order of JointFrame.toe_angles_rad.
    """

    WIRE_NAME: ClassVar[str] = "Skeleton"
    REVISION: ClassVar[int] = 2
    header: Header = DEFAULT_HEADER

    joint_names: tuple[str, ...] = items("str", "skeleton order: JointFrame.joint_angles_rad, then "
                                         "JointFrame.toe_angles_rad", max_len=256)
    parents: tuple[int, ...] = items("int", "index of each joint's parent, -1 = HumanoidRoot",
                                     max_len=256)
    offsets_m: np.ndarray = array("each joint's offset from its parent at rest", shape=(None, 3),
                                  unit="m")
    point_names: tuple[str, ...] = items("str", "order of JointFrame.points_m", max_len=256,
                                         default=POINT_NAMES)

    def check(self) -> None:
        n = len(self.joint_names)
        cross_check(len(self.parents) == n, "parents", "shape", f"needs {n} entries")
        cross_check(len(self.offsets_m) == n, "offsets_m", "shape", f"needs {n} rows")
        for i, p in enumerate(self.parents):
            cross_check(-1 <= p < i, f"parents[{i}]", "range", "a parent must come before its child")


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class JointFrameMsg:
    """One animation frame of one agent (gait/frames, stream)."""

    WIRE_NAME: ClassVar[str] = "JointFrame"
    REVISION: ClassVar[int] = 2
    header: Header = DEFAULT_HEADER

    t_s: float = f64("time since the walk started", unit="s")
    step_index: int = i64("the step in progress, -1 before the first", ge=-1, le=10_000_000)
    phase: str = text("stand, T1 terminal swing, T2 double support, T3 initial swing", enum=PHASES)
    support: str = text("which foot carries the body", enum=SUPPORTS)
    pelvis_position_m: np.ndarray = array("HumanoidRoot in the world", shape=(3,), unit="m")
    pelvis_rpy_rad: np.ndarray = array("HumanoidRoot roll, pitch, yaw", shape=(3,), unit="rad")
    joint_angles_rad: np.ndarray = array("in skeleton order (footfall.core.body.JOINT_NAMES)",
                                         shape=(JOINT_COUNT,), unit="rad")
    points_m: np.ndarray = array("world positions in POINT_NAMES order", shape=(POINT_COUNT, 3),
                                 unit="m")
    # Revision 2: the toe joints; a revision 1 frame (no field) has straight toes.
    toe_angles_rad: np.ndarray = array("toe joints left, right (TOE_JOINT_NAMES): toes' pitch - foot "
                                       "pitch, + bent up", shape=(TOE_COUNT,), unit="rad",
                                       default=frozen_array([0.0, 0.0]))


@register_struct
@dataclass(frozen=True, slots=True, kw_only=True)
class JointFramesMsg:
    """A block of n frames of one agent, column by column (gait/frames_batch, stream).

    For as-fast-as-possible mode: one message instead of n.  ``phase`` and ``support`` are
    indices into PHASES and SUPPORTS.  ``toe_angles_rad`` has n rows, or none (revision 1
    writers): straight toes (``toe_angles()`` gives the n rows either way).
    """

    WIRE_NAME: ClassVar[str] = "JointFrames"
    REVISION: ClassVar[int] = 2
    header: Header = DEFAULT_HEADER

    t_s: np.ndarray = array(shape=(None,), unit="s")
    step_index: np.ndarray = array(dtypes=("<i4",), shape=(None,))
    phase: np.ndarray = array("indices into PHASES", dtypes=("|u1",), shape=(None,))
    support: np.ndarray = array("indices into SUPPORTS", dtypes=("|u1",), shape=(None,))
    pelvis_position_m: np.ndarray = array(shape=(None, 3), unit="m")
    pelvis_rpy_rad: np.ndarray = array(shape=(None, 3), unit="rad")
    joint_angles_rad: np.ndarray = array(shape=(None, JOINT_COUNT), unit="rad")
    points_m: np.ndarray = array(shape=(None, POINT_COUNT, 3), unit="m")
    toe_angles_rad: np.ndarray = array("toe joints left, right; no rows = straight toes",
                                       shape=(None, TOE_COUNT), unit="rad",
                                       default=frozen_array(np.zeros((0, TOE_COUNT))))

    def check(self) -> None:
        n = len(self.t_s)
        for name in ("step_index", "phase", "support", "pelvis_position_m", "pelvis_rpy_rad",
                     "joint_angles_rad", "points_m"):
            cross_check(len(getattr(self, name)) == n, name, "shape", f"needs {n} rows like t_s")
        cross_check(len(self.toe_angles_rad) in (0, n), "toe_angles_rad", "shape",
                    f"needs {n} rows like t_s, or none (straight toes)")
        cross_check(bool((self.phase < len(PHASES)).all()), "phase", "range", "unknown phase index")
        cross_check(bool((self.support < len(SUPPORTS)).all()), "support", "range",
                    "unknown support index")

    def __len__(self) -> int:
        return len(self.t_s)

    def toe_angles(self) -> np.ndarray:
        """(n, 2) toe angles, zeros when the block carries none."""
        if len(self.toe_angles_rad) == 0 and len(self.t_s):
            return np.zeros((len(self.t_s), TOE_COUNT))
        return np.asarray(self.toe_angles_rad)

    def frame(self, i: int) -> JointFrameMsg:
        """Frame ``i`` of the block as a single JointFrameMsg (same header)."""
        return JointFrameMsg(
            header=self.header, t_s=float(self.t_s[i]), step_index=int(self.step_index[i]),
            phase=PHASES[int(self.phase[i])], support=SUPPORTS[int(self.support[i])],
            pelvis_position_m=self.pelvis_position_m[i], pelvis_rpy_rad=self.pelvis_rpy_rad[i],
            joint_angles_rad=self.joint_angles_rad[i], points_m=self.points_m[i],
            toe_angles_rad=self.toe_angles()[i],
        )
