"""The driver's pace (joint_driver_node._simulate): simulated time runs at ``time_scale`` when
the machine can afford it, joint_states keep their rate when it cannot, and a time scale
below one control step per tick still moves the arm. Checked over DDS against the wall
clock and the commanded motion."""

import time

import numpy as np
import pytest
from test_safety import Q0, _move, _stamps

# both assert the driver's pace against the wall clock
pytestmark = pytest.mark.realtime


def _sim_clock(probe) -> list[tuple[float, float]]:
    """(wall s, the driver's sim_time_s) from its diagnostics."""
    out = []
    for a in probe.got['diag']:
        for s in a.status:
            if s.name.lstrip('/') == 'joint_driver':
                kv = {v.key: v.value for v in s.values}
                if 'sim_time_s' in kv:
                    out.append((a.header.stamp.sec + a.header.stamp.nanosec * 1e-9,
                                float(kv['sim_time_s'])))
    return out


def _start(graph, probe, js, time_scale: float):
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node',
                        ['--ros-args', '-p', f'time_scale:={time_scale}'])
    probe.spin_until(lambda: len(js) > 20 and _sim_clock(probe), 60, 'the driver', [drv])
    cmd = probe.node.create_publisher(type(_move(Q0)), '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    probe.spin_for(1.0)
    return drv, cmd


def test_a_time_scale_below_one_step_per_tick_still_moves_the_arm(graph, probe):
    # 0.05 x real time at 100 Hz is 0.5 ms a tick, half a control step (1 kHz): owed, not lost
    js = _stamps(probe)
    drv, cmd = _start(graph, probe, js, 0.05)
    goal = Q0 + np.array([0.002, 0.0, 0.004, 0.0, 0.0, 0.0, 0.0])
    sent = time.monotonic()
    cmd.publish(_move(goal, t_end=0.2))
    probe.spin_until(lambda: np.abs(js[-1][1] - goal).max() < 1e-4, 30, 'the goal', [drv])
    took = time.monotonic() - sent
    # 0.2 s simulated at 0.05: 4 s of wall time (plus the acceptance), not less
    assert 3.6 < took < 8.0, took
    clock = _sim_clock(probe)[-6:]
    rate = (clock[-1][1] - clock[0][1]) / (clock[-1][0] - clock[0][0])
    assert abs(rate - 0.05) < 0.005, rate


def test_a_time_scale_beyond_the_machine_keeps_joint_states_at_their_rate(graph, probe):
    # 100 x real time asks 1 s of simulation a tick: about 13 ms of compute here, more than
    # the 10 ms period; the driver simulates what half a period affords and publishes at 100 Hz
    js = _stamps(probe)
    drv, cmd = _start(graph, probe, js, 100.0)
    goal = Q0 + np.array([0.02, 0.0, 0.05, -0.05, 0.05, 0.0, 0.05])
    probe.spin_for(2.0)
    # held by its brakes the driver simulates nothing: its clock keeps time_scale exactly
    idle = _sim_clock(probe)[-3:]
    rate = (idle[-1][1] - idle[0][1]) / (idle[-1][0] - idle[0][0])
    assert abs(rate - 100.0) < 5.0, rate
    start = len(js)
    clock0 = _sim_clock(probe)[-1]
    cmd.publish(_move(goal, t_end=120.0))
    probe.spin_for(3.0)
    t = np.array([s for s, _ in js[start:]])
    assert len(t) >= 0.95 * 100 * (t[-1] - t[0]), f'{len(t)} joint states in {t[-1] - t[0]:.2f} s'
    assert np.diff(t).max() < 0.050
    clock1 = _sim_clock(probe)[-1]
    rate = (clock1[1] - clock0[1]) / (clock1[0] - clock0[0])
    # slower than asked, yet far faster than real time (20-100x alone; 9.9x once beside a
    # main job in a loop: the bound guards a driver that falls back to the wall clock, 1x)
    assert 5.0 < rate <= 101.0, rate
    probe.spin_until(lambda: np.abs(js[-1][1] - goal).max() < 1e-4, 60, 'the goal', [drv])
