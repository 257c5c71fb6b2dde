"""The true surface as a height field (roboturb_sim.surfaces) against analytic references."""

import numpy as np
import pytest

from roboturb_sim.blade import BladeSpec, blade_grid, blade_heights, pit_centres
from roboturb_sim.surfaces import HeightField, blade_field, plane_field


def test_plane_field_is_the_plane():
    rng = np.random.default_rng(1)
    c, n = np.array([0.1, -0.2, 0.3]), np.array([0.3, -0.5, 0.8])
    f = plane_field(c, n)
    n = n / np.linalg.norm(n)
    for p in rng.uniform(-1, 1, (50, 3)):
        depth, normal = f.depth_and_normal(p)
        assert depth == pytest.approx(-n @ (p - c), abs=1e-12)
        assert np.allclose(normal, n, atol=1e-12)


def test_blade_field_holds_the_scanned_blade_without_noise():
    """At the scan's points the noiseless scan lies on the field (the same pits), the noisy
    scan within its noise; the offset moves it along the normal."""
    s = BladeSpec()
    f = blade_field(s)
    P = blade_grid(s, noiseless=True).reshape(-1, 3)
    assert np.abs(f.depths(P)).max() < 1e-12
    noisy = blade_grid(s).reshape(-1, 3)
    assert np.std(f.depths(noisy)) == pytest.approx(s.noise, rel=0.1)
    moved = blade_field(s, offset=-5e-4).depths(P)
    assert np.abs(moved + 5e-4).max() < 0.05 * 5e-4   # first order in the crater's curvature


def test_blade_field_interpolates_between_samples():
    """Bilinear on 1 mm: the error is h^2/8 times the curvature (largest in the pits)."""
    s = BladeSpec()
    f = blade_field(s)
    rng = np.random.default_rng(2)
    x = rng.uniform(-s.length / 2, s.length / 2, 300)
    y = rng.uniform(-s.width / 2, s.width / 2, 300)
    z = blade_heights(s, x, y, pit_centres(s, np.random.default_rng(s.seed)))
    from roboturb_description.transforms import rpy_matrix
    p = np.stack([x, y, z], 1) @ rpy_matrix(s.rpy).T + np.asarray(s.position)
    assert np.abs(f.depths(p)).max() < 2e-5


def test_bad_heights_are_named():
    with pytest.raises(ValueError, match=r'height \(1, 0\)'):
        HeightField(np.eye(3), np.zeros(3), 0, 0, 1, 1, np.array([[0, 0], [np.nan, 0]]))
