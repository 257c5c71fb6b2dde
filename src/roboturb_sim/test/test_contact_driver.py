"""The driver in contact with a compliant surface: position mode versus hybrid force control
(seed 002 eq. 24-29 on the linearizing law), and the contact faults."""

import numpy as np
import pytest

from roboturb_description.transforms import rpy_matrix
from roboturb_sim.arm import roboturb_arm
from roboturb_sim.driver import FAULT, IDLE, DriverSettings
from roboturb_sim.operational import link_frames, tool_position

ARM = roboturb_arm()
KIN, PLANT, Q0 = ARM.kin, ARM.plant, ARM.q0
TOOL = ARM.p_last_tool


def torch_axis(q):
    R, _ = link_frames(PLANT, q)
    return R[-1] @ KIN.T_tool[:3, :3] @ np.array([0.0, 0.0, 1.0])


def make(mode, offset, slope=0.0, **kw):
    """The driver at Q0 with a plane through the tip moved ``offset`` m along the torch axis
    (positive: the surface is deeper than the plan, the tool must go to it), rising towards
    the torch by ``slope`` m per m of rail."""
    tip = tool_position(PLANT, Q0, TOOL)
    z = torch_axis(Q0)
    n = -z - slope * np.array([0.0, 1.0, 0.0])
    s = DriverSettings(control_mode=mode, surface=True,
                       surface_point=tuple(tip + offset * z),
                       surface_normal=tuple(n / np.linalg.norm(n)), **{"sensor_noise": 0.0, **kw})
    return ARM.driver(s)


def slide(d, distance=0.02, duration=4.0):
    """A joint trajectory moving the rail by ``distance`` (the tip slides along the surface)."""
    t = np.linspace(0.05, duration, 80)
    s = (t / duration) ** 3 * (10 - 15 * t / duration + 6 * (t / duration) ** 2)
    q = np.tile(Q0, (len(t), 1))
    q[:, 0] += distance * s
    d.accept(d.names, t, q)


def hold(d, duration=30.0):
    """A commanded trajectory that stays at Q0 (force control acts only while one executes)."""
    d.accept(d.names, [duration], Q0[None, :])


def run(d, duration, dt=0.01):
    out = []
    for _ in range(int(duration / dt)):
        d.advance(dt)
        out.append((d.t, d.contact_state[4], d.contact_state[3], d.state))
        if d.state == FAULT:
            break
    return out


def test_hybrid_goes_to_a_deeper_surface_and_holds_the_force_while_sliding():
    d = make('hybrid', 0.0005)                    # the true surface 0.5 mm off the scan
    slide(d)
    out = run(d, 6.0)
    assert d.state == IDLE, d.last_error
    t = np.array([o[0] for o in out])
    f = np.array([o[1] for o in out])
    depth = np.array([o[2] for o in out])
    late = (t > 2.0) & (t < 3.9)                 # while the slide executes
    assert np.abs(f[late] - 5.0).max() < 0.25      # within 5 % of 5 N while sliding
    assert depth[late].min() > 0                   # never out of contact once there
    assert abs(d.q[0] - (Q0[0] + 0.02)) < 1e-3     # the tangent followed the plan


def test_position_mode_overloads_where_the_surface_rises_and_hybrid_follows_it():
    """A surface 0.5 mm below the plan at the start rising 1.5 mm over the 20 mm slide (1 mm
    above the plan at the end): a stiff position servo (kp = 4e4 1/s^2) first misses it, then
    drives the tool into it (over 20 N at the end on 3e4 N/m); hybrid follows it at 5 N."""
    d = make('position', 0.0005, slope=0.075, kp=4e4, kd=400.0)
    slide(d)
    out = run(d, 5.0)
    f = np.array([o[1] for o in out])
    assert f[:20].max() == 0.0 and d.state == IDLE and f[-1] > 20.0
    h = make('hybrid', 0.0005, slope=0.075)
    slide(h)
    out = run(h, 5.0)
    t = np.array([o[0] for o in out])
    f = np.array([o[1] for o in out])
    assert h.state == IDLE, h.last_error
    assert np.abs(f[(t > 1.5) & (t < 3.9)] - 5.0).max() < 0.25   # while it executes


def test_hybrid_at_rest_has_no_tangential_force():
    """Held in contact at 5 N with friction: at rest the surface's tangential force vanishes
    (with a slip speed below ~1 mm/s the 1 kHz RK4 chatters on the friction instead: the tool
    then reads mu F_n tangentially while its mean position does not move)."""
    d = make('hybrid', 0.0005)
    hold(d)
    run(d, 4.0)
    R, _ = link_frames(PLANT, d.q)
    F_tool = (R[-1] @ KIN.T_tool[:3, :3]).T @ d.contact_F
    assert abs(F_tool[2] + 5.0) < 0.01 and np.linalg.norm(F_tool[:2]) < 0.01


def test_position_mode_loses_contact_where_the_surface_is_deeper():
    d = make('position', 0.0005)
    run(d, 1.0)
    assert d.contact_state[3] < 0 and d.contact_state[4] == 0.0


def test_force_above_the_limit_is_a_fault_that_holds():
    d = make('position', -0.002, max_force=20.0)
    run(d, 2.0)
    assert d.state == FAULT and 'contact force above max_force' in d.last_error


def test_lost_contact_is_a_fault():
    d = make('hybrid', -0.0005, contact_lost_time=0.05)
    hold(d)
    run(d, 1.0)
    assert d.contact_state[1] == 1.0               # contact made
    s = d.settings
    s.surface_point = tuple(np.asarray(s.surface_point) + 0.05 * torch_axis(Q0))  # it drops
    s.max_depth = 0.1
    d.configure(s)
    run(d, 1.0)
    assert d.state == FAULT and 'contact lost' in d.last_error


def test_idle_hybrid_driver_holds_its_posture():
    """No trajectory commanded: no force control, the arm stays where it is (0.5 mm above the
    surface) instead of going to it."""
    d = make('hybrid', 0.0005)
    run(d, 2.0)
    assert d.contact_state[1] == 0.0 and np.abs(d.q - Q0).max() < 1e-3
    hold(d)
    run(d, 2.0)
    assert abs(d.contact_state[4] - 5.0) < 0.25


def test_hybrid_needs_the_surface():
    with pytest.raises(ValueError, match='needs surface:=true'):
        ARM.driver(DriverSettings(control_mode='hybrid'))


def test_the_torch_axis_is_the_published_wrench_z():
    assert np.allclose(rpy_matrix((np.pi, 0.0, np.pi / 2)), KIN.T_tool[:3, :3])


def test_impedance_pressed_on_a_plane_is_two_springs_in_series():
    """Eq. 18 in contact: the reference tip 1 mm inside a plane of stiffness K_s; the target
    impedance K_d and the surface in series give F = delta K_d K_s / (K_d + K_s) (3.53 N for
    4000 and 3e4 N/m), the penetration F / K_s."""
    d = make('impedance', -0.001)
    hold(d)
    out = run(d, 3.0)
    assert d.state != FAULT, d.last_error
    K_d, K_s = 4000.0, d.settings.surface_stiffness
    F = 0.001 * K_d * K_s / (K_d + K_s)
    assert out[-1][1] == pytest.approx(F, rel=1e-3)
    assert out[-1][2] == pytest.approx(F / K_s, rel=1e-3)


def test_impedance_sliding_lags_by_the_friction_over_the_stiffness():
    """Sliding 20 mm along the rail at the same press: the friction pulls the tip back from the
    reference's by mu F / K_d along the motion (0.26 mm; times v / sqrt(v^2 + v_slip^2), the
    friction's regularization at the sliding speed v), the normal force stays."""
    d = make('impedance', -0.001)
    slide(d, distance=0.02, duration=4.0)
    K_d, K_s = 4000.0, d.settings.surface_stiffness
    mu, v_slip = d.settings.surface_friction, d.settings.surface_slip_speed
    F = 0.001 * K_d * K_s / (K_d + K_s)
    n = -torch_axis(Q0)
    lag, expected, force = [], [], []
    for _ in range(300):
        d.advance(0.01)
        if 1.6 < d.t < 2.4:                  # the rail near its top speed
            qr, vr, _ = d.reference()
            tip_r = tool_position(PLANT, qr, TOOL)
            v = (tool_position(PLANT, qr + 1e-6 * vr, TOOL) - tip_r) / 1e-6
            v_t = v - (v @ n) * n
            lag.append(tool_position(PLANT, d.q, TOOL) - tip_r)
            expected.append(-mu * F / K_d * v_t / np.hypot(np.linalg.norm(v_t), v_slip))
            force.append(d.contact_state[4])
    lag, expected = np.mean(lag, axis=0), np.mean(expected, axis=0)
    u = expected / np.linalg.norm(expected)
    assert lag @ u == pytest.approx(np.linalg.norm(expected), rel=0.02)
    assert np.mean(force) == pytest.approx(F, rel=0.01)


def test_an_untared_sensor_biases_the_hybrid_force_by_its_offset():
    """A bias b along the torch axis (the sensor reads -b N with no load, torch_tip z): hybrid
    control regulates the reading, so the true force is off by b."""
    d = make('hybrid', 0.0005, sensor_bias=(0.0, 0.0, -1.0))   # reads 1 N too much
    hold(d)
    run(d, 4.0)
    R, _ = link_frames(PLANT, d.q)
    F_tool = (R[-1] @ KIN.T_tool[:3, :3]).T @ d.contact_F
    assert d.contact_state[4] == pytest.approx(5.0, abs=0.01)      # the reading
    assert -F_tool[2] == pytest.approx(4.0, abs=0.01)              # the true force


@pytest.mark.parametrize('controller', ['pd', 'eq_3_20'])
def test_a_control_law_the_contact_loop_does_not_apply_is_refused_not_ignored(controller):
    from roboturb_sim.driver import check_driver_settings
    assert check_driver_settings(DriverSettings(controller=controller)) is None
    reason = check_driver_settings(DriverSettings(surface=True, controller=controller))
    assert f'controller {controller} is not available with surface:=true' in reason
    assert check_driver_settings(DriverSettings(surface=True, controller='eq_3_17')) is None
    assert 'continuous' in check_driver_settings(DriverSettings(surface=True, continuous=True))
