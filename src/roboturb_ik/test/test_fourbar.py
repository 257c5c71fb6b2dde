"""Closure-error control on the four-bar of seed 001, §6.3.1 (eq. 6.16-6.18); Fig. 6.4's gain
sweep is tested with the study (roboturb_bringup/test/test_fourbar_gains.py)."""

import math

import numpy as np
import pytest

from roboturb_description.model import load_model, model_q0
from roboturb_ik.closure import ClosureSettings, closure_norm, euler_step, integrate_step
from roboturb_ik.network import KinematicNetwork, Partition

SEED = load_model('fourbar')            # the seed's parallelogram
GENERAL = load_model('fourbar_general')  # coupler 0.8 m: a general four-bar


def primary_path(model) -> np.ndarray:
    """q_A(t) = pi/4 + pi/4 sin(pi t / 8) over the model's study duration (§6.3.1)."""
    study = model.data['study']
    t = np.arange(0.0, study['duration'] + 1e-12, study['dt'])
    return math.pi / 4 + math.pi / 4 * np.sin(math.pi * t / 8)


def analytic(qa: float, branch_ref: np.ndarray, model=GENERAL) -> np.ndarray:
    """Relative angles (B, C, D) by circle intersection (independent of the Davies model)."""
    A1, A2, A3, A4 = (model.data['lengths'][k] for k in ('a1', 'a2', 'a3', 'a4'))
    A = np.array([0.0, 0.0])
    D = np.array([A1, 0.0])
    B = A + A2 * np.array([math.cos(qa), math.sin(qa)])
    d = np.linalg.norm(D - B)
    a = (A3 ** 2 - A4 ** 2 + d ** 2) / (2 * d)
    h = math.sqrt(max(A3 ** 2 - a ** 2, 0.0))
    u = (D - B) / d
    perp = np.array([-u[1], u[0]])
    best = None
    for sgn in (1, -1):
        C = B + a * u + sgn * h * perp
        th = [qa, math.atan2(*(C - B)[::-1]), math.atan2(*(D - C)[::-1]),
              math.atan2(*(A - D)[::-1])]
        rel = np.array([th[1] - th[0], th[2] - th[1], th[3] - th[2]])
        rel = branch_ref + (rel - branch_ref + np.pi) % (2 * np.pi) - np.pi
        if best is None or np.abs(rel - branch_ref).max() < np.abs(best - branch_ref).max():
            best = rel
    return best


def make(model=GENERAL):
    q0 = model_q0(model)
    net = KinematicNetwork(model.joints, model.root, q0, lam=3)
    return net, Partition(net, ['A']), q0


@pytest.mark.parametrize('model', [SEED, GENERAL], ids=['seed', 'general'])
def test_network_structure_and_initial_closure(model):
    net, part, q0 = make(model)
    assert [net.joint_names[i] for i in net.cuts] == ['D']
    assert net.circuits == [['A', 'B', 'C', 'D']]
    assert np.all(np.abs(net.sigma) == 1)
    assert closure_norm(net.evaluate(q0)) < 1e-12
    np.testing.assert_allclose(q0[1:], analytic(q0[0], q0[1:], model), atol=1e-12)


@pytest.mark.parametrize('model', [SEED, GENERAL], ids=['seed', 'general'])
def test_error_control_keeps_the_loop_closed_and_matches_analytic(model):
    net, part, q = make(model)
    settings = ClosureSettings(ke_dt=1.0, tol=1e-10, max_iter=4)
    qa = primary_path(model)
    ev = net.evaluate(q)
    worst_closure = worst_joint = 0.0
    for k in range(1, qa.size):
        q, ev, it = integrate_step(net, part, q, np.array([qa[k] - qa[k - 1]]), ev, settings)
        assert it <= 4
        worst_closure = max(worst_closure, closure_norm(ev))
        worst_joint = max(worst_joint, np.abs(q[1:] - analytic(q[0], q[1:], model)).max())
    assert abs(q[0] - qa[-1]) < 1e-14
    assert worst_closure < 1e-10
    assert worst_joint < 1e-8


def _plain_euler(model):
    net, part, q = make(model)
    qa = primary_path(model)
    for k in range(1, qa.size):
        q = euler_step(part, q, np.array([qa[k] - qa[k - 1]]), net.evaluate(q), None)
    return closure_norm(net.evaluate(q)), np.abs(q[1:] - analytic(q[0], q[1:], model)).max()


def test_plain_euler_drifts_on_a_general_four_bar():
    closure, joint = _plain_euler(GENERAL)
    assert closure > 1e-4 and joint > 1e-4


def test_plain_euler_is_exact_on_the_seeds_parallelogram():
    """a1 = a3, a2 = a4: the joint angles are linear in q_A, so Euler has nothing to drift on."""
    closure, joint = _plain_euler(SEED)
    assert closure < 1e-12 and joint < 1e-12


def test_bad_gains_are_rejected():
    with pytest.raises(ValueError, match='ke_dt'):
        ClosureSettings(ke_dt=2.5)
