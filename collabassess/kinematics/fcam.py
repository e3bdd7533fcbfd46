"""FCAM: fast calibration and motion mapping from a hand-held tracker to a robot tool.

All hand poses are first expressed in the calibrated frame: the tracker frame
(z up; a y-up tracker is converted first) rotated by the registration heading
psi = atan2(R10, R00) of the calibration pose, roll and pitch discarded.

Retargeting from an anchor (hand R_H0, p_H0; robot R_E0, p_E0) with gains k_p, k_r:

    p_E = p_E0 + k_p (p_H - p_H0)                       (straight-line on purpose)
    R_E = Exp(k_r Log(R_H R_H0^T)) R_E0                 (increment in the calibrated frame)

Mirrored retargeting conjugates the hand pose with the Y-Z reflection
Trf = diag(-1, 1, 1, 1): T' = Trf T Trf, i.e. R' = M R M, p' = M p with
M = diag(-1, 1, 1); R' stays a proper rotation.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from collabassess.exception import ParameterError
from collabassess.kinematics.se3 import Array, exp_so3, log_so3, rot_z

__all__ = [
    "FINE_MOTION",
    "LARGE_SCALE",
    "MIRROR",
    "Y_UP_TO_Z_UP",
    "Calibration",
    "Gains",
    "OperationFlow",
    "Phase",
    "Retargeter",
    "capture_hand",
    "heading",
    "mirror",
    "y_up_to_z_up",
]

#: A y-up tracker frame (x right, y up, z back, as SteamVR reports) -> z-up (x, -z, y).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
MIRROR = np.diag([-1.0, 1.0, 1.0])


def _float64(values: Array) -> Array:
    """Poses are computed in float64 whatever the caller's dtype (float32 tracker data)."""
    return np.asarray(values, dtype=np.float64)


def y_up_to_z_up(rotation: Array, position: Array) -> tuple[Array, Array]:
    """A y-up tracker pose in the z-up convention (x stays, y becomes z, z becomes -y)."""
    rotation, position = _float64(rotation), _float64(position)
    return Y_UP_TO_Z_UP @ rotation @ Y_UP_TO_Z_UP.T, Y_UP_TO_Z_UP @ position


def heading(rotation: Array) -> float:
    """Psi = atan2(R10, R00): the yaw of a z-up rotation (Thm 3.3.1, eq. 5.1)."""
    rotation = _float64(rotation)
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


@dataclass(frozen=True)
class Calibration:
    """Heading-only calibration: hand poses are rotated by Rz(-psi) about the origin."""

    psi: float = 0.0

    @classmethod
    def from_pose(cls, rotation: Array) -> Calibration:
        """Keep only the heading of the registration pose (Thm 3.3.1)."""
        return cls(heading(rotation))

    def apply(self, rotation: Array, position: Array) -> tuple[Array, Array]:
        """A z-up tracker pose in the robot-aligned (calibrated) frame."""
        c = rot_z(-self.psi)
        return c @ _float64(rotation), c @ _float64(position)


def mirror(rotation: Array, position: Array) -> tuple[Array, Array]:
    """Conjugation by the Y-Z reflection (Def. 3.3.1): mirror x, keep y and z."""
    return MIRROR @ _float64(rotation) @ MIRROR, MIRROR @ _float64(position)


@dataclass(frozen=True)
class Gains:
    """Translation and rotation gains (k_p, k_r) of one retargeting mode."""

    k_p: float
    k_r: float


LARGE_SCALE = Gains(1.0, 1.0)
FINE_MOTION = Gains(0.2, 0.5)


class Retargeter:
    """Maps calibrated hand poses to robot targets, with anchors, modes and a clutch."""

    def __init__(
        self,
        robot_rotation: Array,
        robot_position: Array,
        gains: Gains = LARGE_SCALE,
        mirrored: bool = False,
    ):
        self.gains = gains
        self.mirrored = mirrored
        self.target_rotation = np.array(robot_rotation, dtype=float)
        self.target_position = np.array(robot_position, dtype=float)
        self._hand_anchor: tuple[Array, Array] | None = None
        self._robot_anchor = (self.target_rotation.copy(), self.target_position.copy())
        self.clutched = False

    def _hand(self, rotation: Array, position: Array) -> tuple[Array, Array]:
        return mirror(rotation, position) if self.mirrored else (rotation, position)

    def anchor(self, hand_rotation: Array, hand_position: Array) -> None:
        """Record hand and robot poses; later motion is relative to them (no jump)."""
        self._hand_anchor = self._hand(_float64(hand_rotation), _float64(hand_position))
        self._robot_anchor = (self.target_rotation.copy(), self.target_position.copy())

    def set_gains(self, gains: Gains, hand_rotation: Array, hand_position: Array) -> None:
        """Switch mode; re-anchoring keeps the target where it is."""
        self.gains = gains
        self.anchor(hand_rotation, hand_position)

    def clutch(self, engaged: bool, hand_rotation: Array, hand_position: Array) -> None:
        """While the clutch is held the robot stays; on release the hand is re-anchored."""
        if self.clutched and not engaged:
            self.anchor(hand_rotation, hand_position)
        self.clutched = engaged

    def update(self, hand_rotation: Array, hand_position: Array) -> tuple[Array, Array]:
        """The robot target for the current (calibrated) hand pose."""
        if self._hand_anchor is None:
            self.anchor(hand_rotation, hand_position)
        if self.clutched:
            return self.target_rotation, self.target_position
        assert self._hand_anchor is not None
        rotation, position = self._hand(_float64(hand_rotation), _float64(hand_position))
        r_h0, p_h0 = self._hand_anchor
        r_e0, p_e0 = self._robot_anchor
        increment = rotation @ r_h0.T
        self.target_rotation = exp_so3(self.gains.k_r * log_so3(increment)) @ r_e0
        self.target_position = p_e0 + self.gains.k_p * (position - p_h0)
        # Past 180 deg from the anchor the logarithm wraps; re-anchor long before.
        if np.linalg.norm(log_so3(increment)) > np.radians(150):
            self.anchor(hand_rotation, hand_position)
        return self.target_rotation, self.target_position


def capture_hand(
    shoulder: Array,
    upper_arm: Array,
    forearm: Array,
    hand: Array,
    upper_length: float,
    forearm_length: float,
    hand_length: float,
) -> tuple[Array, Array]:
    """Model-based capture (Thm 3.3.2, eq. 3.21-3.25): the hand pose from arm sensors.

    Each segment points along its sensor's x axis; the hand pose is the chain
    shoulder -> elbow -> wrist -> palm.
    """
    x = np.array([1.0, 0.0, 0.0])
    shoulder, upper_arm, forearm, hand = (_float64(a) for a in (shoulder, upper_arm, forearm, hand))
    elbow = shoulder + upper_arm @ x * float(upper_length)
    wrist = elbow + forearm @ x * float(forearm_length)
    palm = wrist + hand @ x * float(hand_length)
    return hand, palm


class Phase(Enum):
    """The phases of the operation flow (Figure 3.9)."""

    IDLE = "idle"
    LARGE_SCALE = "large-scale guidance"
    FINE_MOTION = "fine-motion tuning"
    ENDED = "ended"


class OperationFlow:
    """The operation flow of Figure 3.9, as a state machine.

    idle -> heading registration (B1) -> large-scale guidance <-> fine-motion
    tuning (B2); clutch at any time; cutter on the trigger; the menu button ends.
    """

    def __init__(self) -> None:
        self.phase = Phase.IDLE
        self.cutter = False
        self.clutch = False
        self.log: list[tuple[str, str]] = []

    def press(self, button: str) -> Phase:
        """Press ``button`` (B1, B2, trigger, clutch, menu); returns the new phase."""
        before = self.phase
        if self.phase is Phase.ENDED:
            raise ParameterError(f"the demonstration has ended; {button!r} is ignored")
        if button == "B1" and self.phase is Phase.IDLE:
            self.phase = Phase.LARGE_SCALE
        elif button == "B2" and self.phase is Phase.LARGE_SCALE:
            self.phase = Phase.FINE_MOTION
        elif button == "B2" and self.phase is Phase.FINE_MOTION:
            self.phase = Phase.LARGE_SCALE
        elif button == "clutch":
            self.clutch = not self.clutch
        elif button == "trigger" and self.phase in (Phase.LARGE_SCALE, Phase.FINE_MOTION):
            self.cutter = not self.cutter
        elif button == "menu" and self.phase is not Phase.IDLE:
            self.phase = Phase.ENDED
        else:
            raise ParameterError(f"button {button!r} does nothing in phase {self.phase.value!r}")
        self.log.append((button, f"{before.value} -> {self.phase.value}"))
        return self.phase
