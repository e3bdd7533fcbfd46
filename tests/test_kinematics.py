"""SE(3) helpers and FCAM retargeting: property tests."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import RigidTransform, Rotation

from collabassess.kinematics.fcam import (
    FINE_MOTION,
    LARGE_SCALE,
    Calibration,
    Gains,
    OperationFlow,
    Phase,
    Retargeter,
    capture_hand,
    heading,
    mirror,
    y_up_to_z_up,
)
from collabassess.kinematics.se3 import (
    exp_se3,
    exp_so3,
    log_se3,
    log_so3,
    rot_z,
    twist_from_scipy,
    twist_to_scipy,
)

vectors = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array)


def random_rotation(seed: int) -> np.ndarray:
    return Rotation.random(random_state=seed).as_matrix()


@settings(max_examples=100)
@given(vectors, st.floats(1e-9, np.pi - 1e-6))
def test_so3_round_trip_near_zero_and_pi(direction: np.ndarray, angle: float) -> None:
    if np.linalg.norm(direction) < 1e-3:
        return
    phi = direction / np.linalg.norm(direction) * angle
    back = log_so3(exp_so3(phi))
    assert np.allclose(exp_so3(back), exp_so3(phi), atol=1e-9)
    if angle < np.pi - 1e-3:
        assert np.allclose(back, phi, atol=1e-8)


@settings(max_examples=100)
@given(vectors, vectors, st.sampled_from([1e-8, 1e-3, 1.0, 3.1]))
def test_se3_round_trip_and_scipy_boundary(rho: np.ndarray, axis: np.ndarray, angle: float) -> None:
    if np.linalg.norm(axis) < 1e-3:
        return
    xi = np.concatenate([rho, axis / np.linalg.norm(axis) * angle])
    pose = exp_se3(xi)
    assert np.allclose(log_se3(pose), xi, atol=1e-7)
    theirs = RigidTransform.from_exp_coords(twist_to_scipy(xi)).as_matrix()
    assert np.allclose(theirs, pose, atol=1e-9)
    assert np.allclose(twist_from_scipy(twist_to_scipy(xi)), xi)


def test_vectorised_over_poses() -> None:
    xi = np.random.default_rng(0).normal(size=(10, 6)) * 0.5
    assert np.allclose(log_se3(exp_se3(xi)), xi)


def test_unit_gains_identity_calibration_copy_the_hand_increment() -> None:
    hand_r, hand_p = random_rotation(1), np.array([0.1, 0.2, 0.3])
    robot_r, robot_p = random_rotation(2), np.array([0.5, 0.0, 0.4])
    mapping = Retargeter(robot_r, robot_p, LARGE_SCALE)
    mapping.anchor(hand_r, hand_p)
    step = exp_so3([0.2, -0.1, 0.3])
    new_r, new_p = mapping.update(step @ hand_r, hand_p + np.array([0.01, 0.02, -0.03]))
    assert np.allclose(new_p - robot_p, [0.01, 0.02, -0.03])
    assert np.allclose(new_r @ robot_r.T, step)  # same increment, same direction


def test_clutch_holds_and_reengages_without_jump_and_strokes_compose() -> None:
    mapping = Retargeter(np.eye(3), np.zeros(3), LARGE_SCALE)
    hand = np.zeros(3)
    mapping.anchor(np.eye(3), hand)
    total = np.zeros(3)
    for _ in range(3):  # three strokes of 5 cm, returning the hand with the clutch held
        _r, p = mapping.update(np.eye(3), hand + np.array([0.05, 0, 0]))
        total += [0.05, 0, 0]
        assert np.allclose(p, total)
        mapping.clutch(True, np.eye(3), hand + np.array([0.05, 0, 0]))
        held = mapping.update(np.eye(3), hand - [0.2, 0, 0])[1]
        assert np.allclose(held, total)  # the robot stays while the hand moves
        mapping.clutch(False, np.eye(3), hand)
        assert np.allclose(mapping.update(np.eye(3), hand)[1], total)  # no jump
    assert np.allclose(mapping.target_position, [0.15, 0, 0])


def test_mode_switch_does_not_jump() -> None:
    mapping = Retargeter(np.eye(3), np.zeros(3), LARGE_SCALE)
    mapping.anchor(np.eye(3), np.zeros(3))
    before = mapping.update(np.eye(3), np.array([0.1, 0.0, 0.0]))[1].copy()
    mapping.set_gains(FINE_MOTION, np.eye(3), np.array([0.1, 0.0, 0.0]))
    assert np.allclose(mapping.update(np.eye(3), np.array([0.1, 0.0, 0.0]))[1], before)
    after = mapping.update(np.eye(3), np.array([0.2, 0.0, 0.0]))[1]
    assert np.allclose(after - before, [FINE_MOTION.k_p * 0.1, 0, 0])


@settings(max_examples=60)
@given(st.floats(-3, 3), st.floats(-0.6, 0.6), st.floats(-0.6, 0.6))
def test_heading_calibration_ignores_roll_and_pitch(yaw: float, pitch: float, roll: float) -> None:
    rotation = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    assert heading(rotation) == pytest.approx(yaw, abs=1e-9)
    calibrated, _ = Calibration.from_pose(rotation).apply(rotation, np.zeros(3))
    assert heading(calibrated) == pytest.approx(0.0, abs=1e-9)


def test_y_up_tracker_conversion() -> None:
    r, p = y_up_to_z_up(np.eye(3), np.array([0.0, 1.0, 0.0]))  # "up" in a y-up tracker
    assert np.allclose(p, [0, 0, 1]) and np.allclose(r, np.eye(3))


@settings(max_examples=60)
@given(st.integers(0, 10_000), vectors)
def test_mirror_is_a_proper_rotation_mirroring_x(seed: int, position: np.ndarray) -> None:
    r, p = mirror(random_rotation(seed), position)
    assert np.linalg.det(r) == pytest.approx(1.0)
    assert np.allclose(p, [-position[0], position[1], position[2]])


def test_mirrored_retargeting_moves_robot_the_other_way_in_x() -> None:
    mapping = Retargeter(np.eye(3), np.zeros(3), Gains(1, 1), mirrored=True)
    mapping.anchor(np.eye(3), np.zeros(3))
    _, p = mapping.update(np.eye(3), np.array([0.1, 0.2, 0.3]))
    assert np.allclose(p, [-0.1, 0.2, 0.3])
    r, _ = mapping.update(rot_z(0.3), np.zeros(3))
    assert np.allclose(r, rot_z(-0.3))  # a mirrored yaw


def test_model_based_capture() -> None:
    _, palm = capture_hand(np.zeros(3), np.eye(3), rot_z(np.pi / 2), np.eye(3), 0.3, 0.25, 0.1)
    assert np.allclose(palm, [0.3 + 0.1, 0.25, 0])


def test_operation_flow() -> None:
    flow = OperationFlow()
    with pytest.raises(ValueError, match="does nothing"):
        flow.press("B2")
    assert flow.press("B1") is Phase.LARGE_SCALE
    assert flow.press("B2") is Phase.FINE_MOTION
    flow.press("trigger")
    assert flow.cutter
    assert flow.press("B2") is Phase.LARGE_SCALE
    assert flow.press("menu") is Phase.ENDED


def test_se3_round_trip_within_1e12_over_every_angle() -> None:
    """Sweep |phi| logarithmically from 1e-12 to pi - 1e-6, the switch of the series included."""
    from scipy.spatial.transform import RigidTransform

    from collabassess.kinematics.se3 import SERIES_BELOW, twist_to_scipy

    rng = np.random.default_rng(13)
    angles = np.concatenate(
        [
            np.logspace(-12, np.log10(np.pi - 1e-6), 400),
            SERIES_BELOW * (1 + np.array([-1e-9, 0.0, 1e-9])),
            [1.01e-5, 1e-4, 0.0],
        ]
    )
    for theta in angles:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        xi = np.concatenate([rng.normal(size=3), theta * axis])
        pose = exp_se3(xi)
        reference = RigidTransform.from_exp_coords(twist_to_scipy(xi)).as_matrix()
        assert np.allclose(pose, reference, rtol=0, atol=1e-13), theta
        back = log_se3(pose)
        assert np.linalg.norm(back - xi) <= 1e-12 * np.linalg.norm(xi) + 1e-300, theta


def test_left_jacobian_coefficients_against_exact_series() -> None:
    from collabassess.kinematics.se3 import _coefficients

    for t in np.logspace(-8, np.log10(np.pi - 1e-6), 60):
        got = [float(v) for v in _coefficients(np.array(t))]
        for value, reference in zip(got, _coefficients_to_50_digits(float(t)), strict=True):
            assert value == pytest.approx(reference, rel=1e-13), t


def test_rotation_gain_scales_the_rotation_vector() -> None:
    """k_r = 0.5: a hand turn of 0.4 rad about x moves the tool 0.2 rad about x."""
    robot_r = Rotation.from_rotvec([0.0, 0.3, 0.0]).as_matrix()
    mapping = Retargeter(robot_r, np.zeros(3), FINE_MOTION)
    mapping.anchor(np.eye(3), np.zeros(3))
    hand = Rotation.from_rotvec([0.4, 0.0, 0.0]).as_matrix()
    r, p = mapping.update(hand, np.array([0.1, 0.0, -0.05]))
    expected = Rotation.from_rotvec([0.2, 0.0, 0.0]).as_matrix() @ robot_r
    assert np.allclose(r, expected, atol=1e-14)
    assert np.allclose(p, [0.02, 0.0, -0.01], atol=1e-15)  # k_p = 0.2
    assert (FINE_MOTION.k_p, FINE_MOTION.k_r) == (0.2, 0.5)
    assert (LARGE_SCALE.k_p, LARGE_SCALE.k_r) == (1.0, 1.0)


def test_releasing_a_clutch_that_was_not_held_changes_nothing() -> None:
    mapping = Retargeter(np.eye(3), np.zeros(3), LARGE_SCALE)
    mapping.anchor(np.eye(3), np.zeros(3))
    mapping.update(np.eye(3), np.array([0.1, 0.0, 0.0]))
    mapping.clutch(False, np.eye(3), np.array([0.3, 0.0, 0.0]))  # not held: no re-anchor
    assert not mapping.clutched
    _, p = mapping.update(np.eye(3), np.array([0.3, 0.0, 0.0]))
    assert np.allclose(p, [0.3, 0.0, 0.0])
    # Holding twice keeps it held; the first update anchors a fresh retargeter.
    mapping.clutch(True, np.eye(3), np.zeros(3))
    mapping.clutch(True, np.eye(3), np.zeros(3))
    assert mapping.clutched
    fresh = Retargeter(np.eye(3), np.array([1.0, 0.0, 0.0]))
    assert np.allclose(fresh.update(np.eye(3), np.array([5.0, 5.0, 5.0]))[1], [1.0, 0.0, 0.0])


def test_large_turns_re_anchor_before_the_logarithm_wraps() -> None:
    """k_r = 1/2.  Past 150 deg from the anchor the retargeter re-anchors: after a hand turn
    of 160 deg (tool 80 deg) another 40 deg gives 100 deg, not 0.5 * (-160) = -80 deg."""
    mapping = Retargeter(np.eye(3), np.zeros(3), FINE_MOTION)
    mapping.anchor(np.eye(3), np.zeros(3))
    r, _ = mapping.update(rot_z(np.radians(160)), np.zeros(3))
    assert np.allclose(r, rot_z(np.radians(80)), atol=1e-12)
    r, _ = mapping.update(rot_z(np.radians(200)), np.zeros(3))
    assert np.allclose(r, rot_z(np.radians(100)), atol=1e-12)
    below = Retargeter(np.eye(3), np.zeros(3), FINE_MOTION)
    below.anchor(np.eye(3), np.zeros(3))
    below.update(rot_z(np.radians(140)), np.zeros(3))
    r, _ = below.update(rot_z(np.radians(100)), np.zeros(3))
    assert np.allclose(r, rot_z(np.radians(50)), atol=1e-12)  # same anchor: 0.5 * 100 deg


def test_a_re_anchor_keeps_the_hand_position_too() -> None:
    """k_p = 0.2.  The re-anchor after a 160 deg turn records where the hand is: a later
    move of the hand moves the tool by 0.2 times it from where the tool then was."""
    mapping = Retargeter(np.eye(3), np.zeros(3), FINE_MOTION)
    mapping.anchor(np.eye(3), np.zeros(3))
    _, p = mapping.update(rot_z(np.radians(160)), np.array([1.0, 2.0, 3.0]))
    assert np.allclose(p, [0.2, 0.4, 0.6], atol=1e-15)
    _, p = mapping.update(rot_z(np.radians(160)), np.array([2.0, 2.0, 8.0]))
    assert np.allclose(p, [0.2 + 0.2, 0.4, 0.6 + 1.0], atol=1e-15)


@pytest.mark.parametrize("button", ["B2", "trigger", "menu", "reset"])
def test_buttons_that_do_nothing_while_idle_are_refused(button: str) -> None:
    flow = OperationFlow()
    with pytest.raises(ValueError, match="does nothing in phase 'idle'"):
        flow.press(button)
    assert flow.phase is Phase.IDLE and not flow.cutter and flow.log == []


def test_operation_flow_log_clutch_and_end() -> None:
    flow = OperationFlow()
    assert flow.press("clutch") is Phase.IDLE and flow.clutch  # the clutch works at any time
    flow.press("clutch")
    assert not flow.clutch
    flow.press("B1")
    with pytest.raises(ValueError, match="does nothing"):
        flow.press("B1")
    flow.press("B2")
    flow.press("trigger")
    flow.press("trigger")
    assert not flow.cutter
    assert flow.press("menu") is Phase.ENDED
    with pytest.raises(ValueError, match="has ended"):
        flow.press("B1")
    assert flow.log == [
        ("clutch", "idle -> idle"),
        ("clutch", "idle -> idle"),
        ("B1", "idle -> large-scale guidance"),
        ("B2", "large-scale guidance -> fine-motion tuning"),
        ("trigger", "fine-motion tuning -> fine-motion tuning"),
        ("trigger", "fine-motion tuning -> fine-motion tuning"),
        ("menu", "fine-motion tuning -> ended"),
    ]


def test_heading_calibration_rotates_positions_too() -> None:
    calibration = Calibration.from_pose(rot_z(np.pi / 2))
    assert calibration.psi == pytest.approx(np.pi / 2)
    r, p = calibration.apply(rot_z(np.pi / 2), np.array([0.0, 1.0, 0.5]))
    assert np.allclose(r, np.eye(3)) and np.allclose(p, [1.0, 0.0, 0.5])


def test_y_up_conversion_of_a_rotation() -> None:
    """A turn about the y-up tracker's vertical (y) is a turn about z after conversion."""
    r, p = y_up_to_z_up(Rotation.from_rotvec([0.0, 0.7, 0.0]).as_matrix(), np.array([1.0, 0, 2]))
    assert np.allclose(r, rot_z(0.7)) and np.allclose(p, [1.0, -2.0, 0.0])


def _coefficients_to_50_digits(t: float) -> tuple[float, float, float]:
    import math
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 50
        x = Decimal(t)
        f = math.factorial
        a = sum((-1) ** k * x ** (2 * k) / Decimal(f(2 * k + 2)) for k in range(40))
        b = sum((-1) ** k * x ** (2 * k) / Decimal(f(2 * k + 3)) for k in range(40))
        h = x / 2
        sin = sum((-1) ** k * h ** (2 * k + 1) / Decimal(f(2 * k + 1)) for k in range(60))
        cos = sum((-1) ** k * h ** (2 * k) / Decimal(f(2 * k)) for k in range(60))
        return float(a), float(b), float((1 - h * cos / sin) / (x * x))


def test_series_coefficients_within_two_ulp_below_the_switch() -> None:
    """Below SERIES_BELOW the Taylor series give a, b, c to 2 eps (1.5 eps seen)."""
    from collabassess.kinematics.se3 import SERIES_BELOW, _coefficients

    angles = [*np.linspace(0.05, SERIES_BELOW, 40, endpoint=False), SERIES_BELOW * (1 - 1e-12)]
    for t in angles:
        got = [float(v) for v in _coefficients(np.array(t))]
        for value, reference in zip(got, _coefficients_to_50_digits(float(t)), strict=True):
            assert value == pytest.approx(reference, rel=2 * np.finfo(float).eps, abs=0), t


def test_coefficients_at_zero_are_the_limits_without_warnings() -> None:
    import warnings

    from collabassess.kinematics.se3 import _coefficients

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a, b, c = _coefficients(np.array([0.0, 1.0]))
    assert (a[0], b[0], c[0]) == (0.5, 1 / 6, 1 / 12)
    assert (a[1], b[1]) == pytest.approx((1 - np.cos(1.0), 1 - np.sin(1.0)), rel=1e-15)


@pytest.mark.parametrize("batch", [(), (2,), (2, 3)])
def test_shapes_of_exp_and_log_for_single_and_batched_poses(batch: tuple[int, ...]) -> None:
    rng = np.random.default_rng(3)
    xi = rng.normal(size=(*batch, 6)) * 0.4
    pose = exp_se3(xi)
    assert pose.shape == (*batch, 4, 4)
    assert np.allclose(pose[..., 3, :], [0, 0, 0, 1])
    assert log_se3(pose).shape == (*batch, 6)
    assert exp_so3(xi[..., 3:]).shape == (*batch, 3, 3)
    assert log_so3(pose[..., :3, :3]).shape == (*batch, 3)
    flat = xi.reshape(-1, 6)
    for i, row in enumerate(exp_se3(flat)):
        assert np.allclose(row, RigidTransform.from_exp_coords(twist_to_scipy(flat[i])).as_matrix())


def test_twist_order_conversion_of_integer_and_batched_twists() -> None:
    swapped = twist_to_scipy([1, 2, 3, 4, 5, 6])
    assert swapped.dtype == np.float64 and swapped.tolist() == [4, 5, 6, 1, 2, 3]
    back = twist_from_scipy([4, 5, 6, 1, 2, 3])
    assert back.dtype == np.float64 and back.tolist() == [1, 2, 3, 4, 5, 6]
    batch = np.arange(12.0).reshape(2, 6)
    assert twist_to_scipy(batch).tolist() == [[3, 4, 5, 0, 1, 2], [9, 10, 11, 6, 7, 8]]
    assert twist_from_scipy(twist_to_scipy(batch)).tolist() == batch.tolist()


def test_integer_inputs_are_read_as_floats() -> None:
    from collabassess.kinematics.se3 import hat

    assert hat([1, 2, 3]).tolist() == [[0, -3, 2], [3, 0, -1], [-2, 1, 0]]
    assert np.allclose(exp_so3([0, 0, 0]), np.eye(3))
    assert np.allclose(log_so3(np.eye(3, dtype=int)), 0)
    assert exp_se3([1, 0, 0, 0, 0, 0]).dtype == np.float64
    assert np.allclose(log_se3(np.eye(4, dtype=int)), 0)


def test_a_new_retargeter_starts_where_the_robot_is() -> None:
    """Integer poses are taken as floats; the first hand pose only anchors (no jump)."""
    mapping = Retargeter(np.eye(3, dtype=int), np.array([1, 0, 0]))
    assert mapping.clutched is False
    assert mapping.target_rotation.dtype == np.float64
    assert mapping.target_position.dtype == np.float64
    hand = Rotation.from_rotvec([0.0, 0.0, 1.0]).as_matrix()
    r, p = mapping.update(hand, np.array([0.5, 0.5, 0.5]))
    assert np.allclose(r, np.eye(3)) and np.allclose(p, [1.0, 0.0, 0.0])
    r, p = mapping.update(rot_z(0.2) @ hand, np.array([0.5, 0.7, 0.5]))
    assert np.allclose(r, rot_z(0.2)) and np.allclose(p, [1.0, 0.2, 0.0])


def test_the_re_anchoring_threshold_is_150_degrees() -> None:
    """At 150.5 deg the retargeter re-anchors, at 149.5 deg it does not (k_r = 1/2)."""
    for turn, anchored_again in ((150.5, True), (149.5, False)):
        mapping = Retargeter(np.eye(3), np.zeros(3), FINE_MOTION)
        mapping.anchor(np.eye(3), np.zeros(3))
        mapping.update(rot_z(np.radians(turn)), np.zeros(3))
        r, _ = mapping.update(rot_z(np.radians(turn + 40)), np.zeros(3))
        # Re-anchored: turn/2 + 20 deg; otherwise (turn + 40)/2 wrapped past 180.
        wrapped = (turn + 40 - 360) / 2
        expected = turn / 2 + 20 if anchored_again else wrapped
        assert np.allclose(r, rot_z(np.radians(expected)), atol=1e-12), turn


def test_operation_flow_starts_idle_with_tools_off() -> None:
    flow = OperationFlow()
    assert flow.phase is Phase.IDLE
    assert flow.cutter is False and flow.clutch is False and flow.log == []
