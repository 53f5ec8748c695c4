"""The spreading equation of a viscous ring (eq 5.16) against Pringle's exact solution."""

import numpy as np
import pytest

from granjax.theory import spreading

EDGES = np.linspace(0.4, 1.6, 601)  # x = sqrt(R/R_0), 600 cells
X = 0.5 * (EDGES[1:] + EDGES[:-1])
START = 0.002  # viscous time of the initial Pringle ring (a delta ring has no grid representation)
THETA = np.array([0.0, 0.005, 0.01, 0.02, 0.033])


@pytest.fixture(scope="module")
def constant_viscosity():
    return spreading.spread(spreading.pringle_solution(X**2, START), EDGES, THETA)


def test_constant_viscosity_matches_pringle_and_conserves_mass(constant_viscosity):
    """Pringle (1981), the thesis's ref [100]: alpha = beta = 0; 1 % of the peak is the issue's bound
    (second-order finite volumes on this grid give ~4e-4)."""
    for theta, tau in zip(THETA, constant_viscosity.optical_depth):
        exact = spreading.pringle_solution(X**2, START + theta)
        assert np.max(np.abs(tau - exact)) < 0.01 * exact.max()
    mass = constant_viscosity.mass
    assert np.max(np.abs(mass / mass[0] - 1.0)) < 1e-10
    # and the exact mass, int tau s ds = 1/2 for Pringle's normalisation, up to the midpoint rule of
    # sampling the initial ring at cell centres: (dx/sigma_x)^2/24 ~ 1e-5 at sigma_x = 0.016 (theta = 0.002)
    assert mass[0] == pytest.approx(0.5, rel=2e-5)


def test_moments_follow_the_exact_variance(constant_viscosity):
    for theta, tau in zip(THETA, constant_viscosity.optical_depth):
        exact = spreading.radial_moments(X, spreading.pringle_solution(X**2, START + theta), EDGES)
        got = spreading.radial_moments(X, tau, EDGES)
        assert got[2] == pytest.approx(exact[2], rel=0.01)
    variance = [spreading.radial_moments(X, tau, EDGES)[2] for tau in constant_viscosity.optical_depth]
    assert np.all(np.diff(variance) > 0)  # the ring spreads (Fig 5.8)


def test_density_dependent_viscosity_spreads_less_and_keeps_tau_non_negative():
    """alpha = 1.5, beta = 1 (Fig 5.7 right, Fig 5.8): a degenerate diffusion with a front; the
    clamped flux keeps tau >= 0 up to the solver tolerance, mass is conserved, and the variance
    grows more slowly than with beta = 0 at the same alpha."""
    tau0 = 0.3 * np.exp(-0.5 * ((X - 1.0) / 0.03) ** 2)
    theta = np.array([0.0, 0.01, 0.035])
    dense = spreading.spread(tau0, EDGES, theta, alpha=1.5, beta=1.0)
    free = spreading.spread(tau0, EDGES, theta, alpha=1.5, beta=0.0)
    assert np.min(dense.optical_depth) > -1e-10
    assert np.max(np.abs(dense.mass / dense.mass[0] - 1.0)) < 1e-10
    v_dense = spreading.radial_moments(X, dense.optical_depth[-1], EDGES)[2]
    v_free = spreading.radial_moments(X, free.optical_depth[-1], EDGES)[2]
    v_start = spreading.radial_moments(X, tau0, EDGES)[2]
    assert v_start < v_dense < v_free


def test_viscous_time_and_the_temperature_fit():
    t = np.linspace(0.0, 5.0, 51)
    constant = spreading.viscous_time(t, np.full_like(t, 2.0), 0.09, 1e-3)
    np.testing.assert_allclose(constant, spreading.viscous_time(t, np.full_like(t, 2.0), 0.09, 1e-3, literal=True))
    ratio = 0.7 * t + 0.2 * t**2
    a0, a1 = spreading.fit_temperature_growth(t, ratio, 2.0)
    assert (a0, a1) == pytest.approx((0.7, 0.2), rel=1e-10)
    # a linearly rising temperature: theta = (12/R^2) (3 k_nu / Omega) (T0 t + T1 t^2/2), exactly (trapezoid)
    rising = spreading.viscous_time(t, 1.0 + t, 0.09, 1e-3)
    np.testing.assert_allclose(rising, 12 / 0.09**2 * 3 * 0.15 / 1e-3 * (t + t**2 / 2), rtol=1e-12)
