"""JointTrajectory, JointState and diagnostics converters (issue 2 acceptance)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from std_msgs.msg import Header

from roboturb_msgs_py import (
    JOINT_NAMES,
    ContractError,
    JointTrajectoryArrays,
    arrays_to_trajectory,
    trajectory_to_arrays,
)
from roboturb_msgs_py.diagnostics import ERROR, diagnostic_array, diagnostic_status, status_values
from roboturb_msgs_py.joint_state import joint_state_arrays, make_joint_state
from roboturb_msgs_py.trajectory import duration_to_seconds, seconds_to_duration


def _traj(n: int, seed: int = 0) -> JointTrajectoryArrays:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.001, 0.1, n))
    return JointTrajectoryArrays(JOINT_NAMES, t, rng.normal(size=(n, 7)),
                                 rng.normal(size=(n, 7)), rng.normal(size=(n, 7)))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 60), st.integers(0, 2**31))
def test_trajectory_round_trip(n, seed):
    traj = _traj(n, seed)
    back = trajectory_to_arrays(arrays_to_trajectory(traj, Header()), JOINT_NAMES)
    assert back.names == JOINT_NAMES
    assert np.array_equal(back.positions, traj.positions)
    assert np.array_equal(back.velocities, traj.velocities)
    assert np.array_equal(back.accelerations, traj.accelerations)
    assert np.max(np.abs(back.t - traj.t)) <= 0.5e-9 + 1e-15 * traj.t.max()


@given(st.floats(0, 1e6, allow_nan=False))
def test_duration_rounds_to_the_nanosecond(t):
    d = seconds_to_duration(t)
    assert 0 <= d.nanosec < 1_000_000_000
    assert abs(duration_to_seconds(d) - t) <= 0.5e-9 + 1e-15 * t


def test_joint_order_is_normalized():
    traj = _traj(5)
    msg = arrays_to_trajectory(traj, Header())
    perm = [6, 0, 5, 1, 4, 2, 3]
    msg.joint_names = [JOINT_NAMES[i] for i in perm]
    for p in msg.points:
        p.positions = [p.positions[i] for i in perm]
        p.velocities, p.accelerations = [], []
    back = trajectory_to_arrays(msg, JOINT_NAMES)
    assert np.array_equal(back.positions, traj.positions)
    assert back.velocities is None and back.accelerations is None


def test_malformed_trajectories_raise():
    msg = arrays_to_trajectory(_traj(5), Header())
    msg.points[3].time_from_start = msg.points[2].time_from_start
    with pytest.raises(ContractError, match='not strictly increasing at point 3'):
        trajectory_to_arrays(msg)
    msg = arrays_to_trajectory(_traj(5), Header())
    msg.joint_names[2] = 'elbow'
    with pytest.raises(ContractError, match=r"unknown \['elbow'\], missing \['joint_3'\]"):
        trajectory_to_arrays(msg, JOINT_NAMES)
    msg = arrays_to_trajectory(_traj(5), Header())
    msg.points[1].velocities = [0.0] * 6
    with pytest.raises(ContractError, match='point 1: 6 velocities for 7 joints'):
        trajectory_to_arrays(msg)
    msg.points = []
    with pytest.raises(ContractError, match='no points'):
        trajectory_to_arrays(msg)
    with pytest.raises(ContractError, match='time_from_start not finite at point 1'):
        JointTrajectoryArrays(JOINT_NAMES, [0.0, np.nan], np.zeros((2, 7)))
    with pytest.raises(ContractError, match=r'positions must have shape \(2, 7\)'):
        JointTrajectoryArrays(JOINT_NAMES, [0.0, 1.0], np.zeros((2, 6)))


def test_joint_state_helpers():
    names = list(JOINT_NAMES)
    msg = make_joint_state(names, Header().stamp, np.arange(7.0), np.ones(7), None)
    msg.name = names[::-1]
    msg.position = msg.position[::-1]
    msg.velocity = msg.velocity[::-1]
    pos, vel, eff = joint_state_arrays(msg, names)
    assert np.array_equal(pos, np.arange(7.0)) and np.array_equal(vel, np.ones(7)) and eff is None
    with pytest.raises(ContractError, match="lacks joints \\['joint_8'\\]"):
        joint_state_arrays(msg, names + ['joint_8'])
    with pytest.raises(ContractError, match='position is not finite for joint joint_2'):
        make_joint_state(names, Header().stamp, np.array([0, np.nan, 0, 0, 0, 0, 0.0]))


@settings(max_examples=50, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=False, width=64), st.integers(-10**9, 10**9))
def test_diagnostics_key_values_read_back_as_the_numbers(x, n):
    """Readers (the main job, rqt) parse key values back: 9 significant digits, nan as 'nan',
    through a real serialize / deserialize of the message."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message, serialize_message
    status = diagnostic_status('planner', ERROR, 'grid: hole at rows 3-5', {'x': x, 'n': n})
    raw = serialize_message(diagnostic_array(Header().stamp, [status]))
    back = deserialize_message(raw, DiagnosticArray)
    values = status_values(back.status[0])
    assert back.status[0].level == ERROR and back.status[0].message == 'grid: hole at rows 3-5'
    assert int(values['n']) == n
    if np.isnan(x):
        assert values['x'] == 'nan'
    else:
        assert float(values['x']) == pytest.approx(x, rel=5e-9, abs=0.0)


@pytest.mark.parametrize('have', ['pva', 'pv', 'p'])
def test_serialized_decoder_equals_the_message_decoder(have):
    from rclpy.serialization import serialize_message

    from roboturb_msgs_py.trajectory import trajectory_from_serialized
    rng = np.random.default_rng(4)
    n = 37
    t = np.cumsum(rng.uniform(0.001, 0.5, n))
    q = rng.normal(size=(n, 7))
    traj = JointTrajectoryArrays(JOINT_NAMES, t, q, rng.normal(size=(n, 7)) if 'v' in have
                                 else None, rng.normal(size=(n, 7)) if 'a' in have else None)
    msg = arrays_to_trajectory(traj, Header(frame_id='roboturb_base'))
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1234, 5678
    msg.joint_names = list(JOINT_NAMES[::-1])           # any order on the wire
    for p in msg.points:
        p.positions = p.positions[::-1]
        if 'v' in have:
            p.velocities = p.velocities[::-1]
        if 'a' in have:
            p.accelerations = p.accelerations[::-1]
    stamp, got = trajectory_from_serialized(serialize_message(msg), JOINT_NAMES)
    want = trajectory_to_arrays(msg, JOINT_NAMES)
    assert stamp == (1234, 5678)
    np.testing.assert_array_equal(got.t, want.t)
    np.testing.assert_array_equal(got.positions, q)
    for label in ('velocities', 'accelerations'):
        a, b = getattr(got, label), getattr(want, label)
        assert (a is None) == (b is None)
        if a is not None:
            np.testing.assert_array_equal(a, b)
    msg.points[5].time_from_start = msg.points[4].time_from_start
    with pytest.raises(ContractError, match='not strictly increasing at point 5'):
        trajectory_from_serialized(serialize_message(msg), JOINT_NAMES)
    with pytest.raises(ContractError, match='truncated'):
        trajectory_from_serialized(serialize_message(msg)[:500], JOINT_NAMES)
