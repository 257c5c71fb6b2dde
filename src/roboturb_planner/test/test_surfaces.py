"""Bézier network, differential geometry and chord rule (seed 001, §2.1, §2.3, eq. 2.1-2.3)."""

import numpy as np
import pytest

from roboturb_planner.bezier import BezierNetwork, subdivide
from roboturb_planner.geometry import normal_curvature
from roboturb_planner.paths import chord_samples, iso_path, oriented_normals

RNG = np.random.default_rng(3)


def test_network_interpolates_every_grid_point():
    G = RNG.normal(size=(9, 12, 3))
    S = BezierNetwork.from_grid(G)
    uu, vv = np.meshgrid(np.arange(12), np.arange(9))
    assert np.abs(S.points(uu.ravel(), vv.ravel()) - G.reshape(-1, 3)).max() < 1e-9


def test_c1_and_c2_across_patch_borders():
    G = RNG.normal(size=(7, 8, 3))
    N = BezierNetwork.from_grid(G).nets                 # (6, 7, 4a, 4b, 3)
    # across u borders: left patch at s = 1 vs right patch at s = 0 (every control row b)
    left, right = N[:, :-1], N[:, 1:]
    d_left = 3 * (left[:, :, 3] - left[:, :, 2])
    d_right = 3 * (right[:, :, 1] - right[:, :, 0])
    scale = np.abs(d_left).max()
    assert np.abs(d_left - d_right).max() <= 1e-9 * scale
    c2_l = 6 * (left[:, :, 3] - 2 * left[:, :, 2] + left[:, :, 1])
    c2_r = 6 * (right[:, :, 2] - 2 * right[:, :, 1] + right[:, :, 0])
    assert np.abs(c2_l - c2_r).max() <= 1e-9 * np.abs(c2_l).max()
    low, high = N[:-1], N[1:]                           # across v borders
    assert np.abs(3 * (low[:, :, :, 3] - low[:, :, :, 2])
                  - 3 * (high[:, :, :, 1] - high[:, :, :, 0])).max() <= 1e-9 * scale


def test_derivatives_match_finite_differences():
    S = BezierNetwork.from_grid(RNG.normal(size=(6, 7, 3)))
    u, v, h = RNG.uniform(0.1, 5.9, 50), RNG.uniform(0.1, 4.9, 50), 1e-5
    d = S.evaluate(u, v)
    fd = lambda f, du, dv: (f(u + du, v + dv) - f(u - du, v - dv)) / (2 * h)  # noqa: E731
    np.testing.assert_allclose(d.Su, fd(S.points, h, 0), atol=1e-7)
    np.testing.assert_allclose(d.Sv, fd(S.points, 0, h), atol=1e-7)
    np.testing.assert_allclose(d.Suu, fd(lambda a, b: S.evaluate(a, b).Su, h, 0), atol=1e-6)
    np.testing.assert_allclose(d.Suv, fd(lambda a, b: S.evaluate(a, b).Su, 0, h), atol=1e-6)
    np.testing.assert_allclose(d.Svv, fd(lambda a, b: S.evaluate(a, b).Sv, 0, h), atol=1e-6)


def test_de_casteljau_halves_reproduce_the_patch():
    S = BezierNetwork.from_grid(RNG.normal(size=(2, 2, 3)))
    q = subdivide(S.nets.reshape(-1, 4, 4, 3))[0]
    for k, (du, dv) in enumerate([(0, 0), (0.5, 0), (0, 0.5), (0.5, 0.5)]):
        s, t = RNG.uniform(0, 1, 2)
        sub = BezierNetwork(q[k][None, None])
        np.testing.assert_allclose(sub.points(np.array([s]), np.array([t])),
                                   S.points(np.array([du + s / 2]), np.array([dv + t / 2])),
                                   atol=1e-14)


def _cylinder(R, spacing=0.005, n=41):
    x = np.linspace(-0.1, 0.1, n)
    th = np.linspace(-0.2, 0.2, n) * 0.5 / R
    X, T = np.meshgrid(x, th)
    return np.stack([X, R * np.sin(T), R * np.cos(T)], axis=-1)


def _sphere(R, n=41):
    a = np.linspace(-0.25, 0.25, n)
    A, B = np.meshgrid(a, a)
    d = np.stack([np.tan(A), np.tan(B), np.ones_like(A)], axis=-1)
    return R * d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize('R', [0.5])
def test_normal_curvature_of_a_cylinder(R):
    S = BezierNetwork.from_grid(_cylinder(R))
    uu, vv = np.meshgrid(np.linspace(8, 32, 9), np.linspace(8, 32, 9))
    d = S.evaluate(uu.ravel(), vv.ravel())
    n = oriented_normals(d, np.array([0, 0, 1.0]))
    k_around = normal_curvature(d, n, np.zeros(81), np.ones(81))   # around the axis
    k_along = normal_curvature(d, n, np.ones(81), np.zeros(81))
    np.testing.assert_allclose(np.abs(k_around), 1 / R, rtol=5e-3)
    assert np.abs(k_along).max() < 1e-3 / R


def test_normal_curvature_of_a_sphere():
    R = 0.3
    S = BezierNetwork.from_grid(_sphere(R))
    uu, vv = np.meshgrid(np.linspace(8, 32, 7), np.linspace(8, 32, 7))
    d = S.evaluate(uu.ravel(), vv.ravel())
    n = oriented_normals(d, np.array([0, 0, 1.0]))
    for a in np.linspace(0, np.pi, 5):
        k = normal_curvature(d, n, np.full(49, np.cos(a)), np.full(49, np.sin(a)))
        np.testing.assert_allclose(np.abs(k), 1 / R, rtol=5e-3)


def test_chord_rule_keeps_the_curve_within_delta_of_each_chord():
    S = BezierNetwork.from_grid(_cylinder(0.05, n=41))
    delta = 1e-4
    uv = iso_path(S, 'v', 20.0, 0.0005)
    samples = chord_samples(S, uv, delta, 0.05, np.array([0, 0, 1.0]))
    assert len(samples) > 5
    worst = 0.0
    for a, b in zip(samples[:-1], samples[1:]):
        w = np.linspace(0, 1, 50)[:, None]
        curve = S.points(*((1 - w) * a + w * b).T)    # the path between the two samples
        p, q = curve[0], curve[-1]
        t = np.clip((curve - p) @ (q - p) / ((q - p) @ (q - p)), 0, 1)
        worst = max(worst, np.linalg.norm(p + t[:, None] * (q - p) - curve, axis=1).max())
    assert worst <= delta
    assert worst > 0.3 * delta       # the rule is not simply taking tiny steps


def _bernstein_patch(net, s, t):
    """Bicubic Bezier patch point at (s, t) in [0, 1]^2, by the Bernstein sum (independent)."""
    from math import comb
    bs = [comb(3, i) * s ** i * (1 - s) ** (3 - i) for i in range(4)]
    bt = [comb(3, j) * t ** j * (1 - t) ** (3 - j) for j in range(4)]
    return sum(bs[i] * bt[j] * net[i, j] for i in range(4) for j in range(4))


def test_compiled_subdivision_equals_de_casteljau_and_reparameterizes_the_patch():
    from roboturb_planner.subdivision_kernel import _quarters
    rng = np.random.default_rng(11)
    nets = rng.normal(size=(6, 4, 4, 3))
    py = subdivide(nets)
    for k, net in enumerate(nets):
        out = np.empty((4, 4, 4, 3))
        _quarters(np.ascontiguousarray(net), out, np.empty((4, 4, 3)), np.empty((4, 4, 3)))
        np.testing.assert_array_equal(out, py[k])
        # quarter q covers (s, t) in [su, su + 1/2] x [tv, tv + 1/2] of the parent patch
        for q, (su, tv) in enumerate([(0, 0), (0.5, 0), (0, 0.5), (0.5, 0.5)]):
            for s, t in rng.uniform(0, 1, (5, 2)):
                np.testing.assert_allclose(_bernstein_patch(out[q], s, t),
                                           _bernstein_patch(net, su + s / 2, tv + t / 2),
                                           atol=1e-12)
