"""optax fits recover known parameters from synthetic ratios (statistics stated per test)."""

import jax.numpy as jnp
import numpy as np
import pytest

from granjax import theory
from granjax.studies import fitting

DENSITIES = (0.010, 0.038, 0.076, 0.152)


def synthetic(model, x, relative_error, seed):
    """Ratios = model * (1 + relative_error * N(0,1)) with their one-sigma errors."""
    rng = np.random.default_rng(seed)
    ratio = np.asarray(model(x)) * (1.0 + relative_error * rng.standard_normal(np.shape(x)))
    return ratio, relative_error * ratio


def within(fit, truth, sigmas=3.5):
    """Every parameter within `sigmas` of its Hessian error (3.5 sigma: < 0.1 % two-sided per parameter)."""
    for name, value in truth.items():
        assert abs(fit.parameters[name] - value) < sigmas * fit.errors[name], (name, fit.parameters, fit.errors)


def test_per_density_fits_recover_parameters():
    x = np.linspace(0.5, 25.0, 40)
    for seed, nu in enumerate((0.010, 0.152)):  # the ends of the thesis range
        delta, epsilon = map(float, theory.barrier_fit_parameters(nu))
        ratio, error = synthetic(lambda x: theory.quadratic_barrier_correction(x, delta, epsilon), x, 0.03, seed)
        fit = fitting.fit_quadratic_barrier(x, ratio, error)
        within(fit, {"delta": delta, "epsilon": epsilon})
        assert fit.errors["delta"] < 0.05 * delta
        assert 0.4 < fit.chi2 / fit.dof < 1.9  # chi^2 with 38 dof: 99 % interval
        q = fit.quality(x, ratio)
        assert abs(np.mean(q) - 1.0) < 3 * 0.03 / np.sqrt(x.size)
    alpha = 0.34
    ratio, error = synthetic(lambda x: theory.linear_barrier_correction(x, alpha), x, 0.03, 11)
    within(fitting.fit_linear_barrier(x, ratio, error), {"alpha": alpha})
    ratio, error = synthetic(lambda x: theory.power_barrier_correction(x, 1.0, 0.677, 1.057), x, 0.03, 12)
    within(fitting.fit_power_barrier(x, ratio, error), {"beta": 0.677, "gamma": 1.057})
    small = np.linspace(0.0, 0.15, 16)
    ratio, error = synthetic(lambda x: theory.attractive_linear_correction(x, 0.75), small, 0.01, 13)
    within(fitting.fit_attractive_linear(small, ratio, error), {"alpha": 0.75})


def eq_4_26_data(seed):
    """30 points per density from eq 4.25/4.26 with the thesis's parameters and 2 % noise, and a
    start perturbed by -10 % / +15 % from the truth."""
    x = np.tile(np.linspace(0.5, 25.0, 30), len(DENSITIES))
    nu = np.repeat(DENSITIES, 30)
    ratio, error = synthetic(lambda x: theory.quadratic_barrier_correction(x, *theory.barrier_fit_parameters(nu)),
                             x, 0.02, seed)
    start = {k: v * (1.15 if i % 2 else 0.9) for i, (k, v) in enumerate(theory.THESIS_BARRIER_FIT.items())}
    return x, nu, ratio, error, start


def test_global_eq_4_26_fit_recovers_the_six_parameters():
    """Data from eq 4.25/4.26 with the thesis's parameters, 2 % noise, fit from a perturbed start."""
    truth = theory.THESIS_BARRIER_FIT
    x, nu, ratio, error, start = eq_4_26_data(seed=7)
    fit = fitting.fit_barrier_densities(x, nu, ratio, error, initial=start)
    within(fit, truth)
    for density in DENSITIES:  # the derived delta(nu) is pinned to better than 2 %
        got = float(theory.barrier_fit_parameters(density, fit.parameters)[0])
        assert abs(got / float(theory.barrier_fit_parameters(density)[0]) - 1) < 0.02


def test_fixed_parameters_stay_and_flat_directions_are_named():
    """a0 fixed at its dilute-limit value 1: the other five still recover (2 % noise, as above).
    A model that sees only a + b cannot tell a from b: both are named undetermined with infinite
    errors, while c beside them keeps a finite error that covers its truth."""
    truth = theory.THESIS_BARRIER_FIT
    x, nu, ratio, error, start = eq_4_26_data(seed=8)
    fit = fitting.fit_barrier_densities(x, nu, ratio, error, initial=start, fixed={"a0": 1.0})
    assert fit.parameters["a0"] == 1.0 and fit.errors["a0"] == 0.0 and fit.undetermined == ()
    within(fit, {k: v for k, v in truth.items() if k != "a0"})

    xs = np.linspace(0.0, 3.0, 30)
    ratio, error = synthetic(lambda x: np.exp(-0.5 * x) * (1 + 0.2 * x), xs, 0.01, 9)
    fit = fitting.fit_model(lambda p, x: jnp.exp(-(p["a"] + p["b"]) * x) * (1 + p["c"] * x),
                            {"a": 0.2, "b": 0.2, "c": 0.1}, xs, ratio, error)
    assert set(fit.undetermined) == {"a", "b"}
    assert np.isinf(fit.errors["a"]) and np.isinf(fit.errors["b"])
    assert np.isfinite(fit.errors["c"]) and abs(fit.parameters["c"] - 0.2) < 3.5 * fit.errors["c"]
    assert abs(fit.parameters["a"] + fit.parameters["b"] - 0.5) < 0.05


def test_arrhenius_slope():
    x = np.linspace(0.2, 3.0, 30)
    rng = np.random.default_rng(3)
    error = np.full_like(x, 0.05)
    y = -0.46 * x + error * rng.standard_normal(x.size)
    alpha, sigma = fitting.arrhenius_slope(x, y, error)
    assert abs(alpha - 0.46) < 3.5 * sigma
    alpha_unweighted, sigma_unweighted = fitting.arrhenius_slope(x, y)
    assert abs(alpha_unweighted - 0.46) < 3.5 * sigma_unweighted
    np.testing.assert_allclose(sigma_unweighted, sigma, rtol=0.4)  # residual scatter ~ the stated error


def test_bootstrap_over_replicas_matches_the_hessian_and_sees_extra_scatter():
    """8 replicas of eq 4.25 data (4 % noise each). With only the stated noise, the bootstrap spread
    of delta must agree with the Hessian error: for R = 8 replicas the bootstrap standard deviation
    is itself uncertain by ~1/sqrt(2 R) = 25 % and biased low by sqrt((R-1)/R), so the bound is a
    factor 1.6 either way (~2 sigma). With an 8 % offset per replica (on all its points) that the
    stated errors leave out, the spread must grow beyond that factor: a common offset of
    0.08/sqrt(8) in ln y outweighs 40 points of 0.04/sqrt(8) noise."""
    x = np.linspace(0.5, 25.0, 40)
    delta, epsilon = map(float, theory.barrier_fit_parameters(0.076))
    replicas = [synthetic(lambda x: theory.quadratic_barrier_correction(x, delta, epsilon), x, 0.04, 100 + r)
                for r in range(8)]
    ratio, error = (np.stack(column) for column in zip(*replicas))
    fit = fitting.fit_quadratic_barrier(x, ratio, error, bootstrap=200, seed=1)
    within(fit, {"delta": delta, "epsilon": epsilon})
    assert 1 / 1.6 < fit.bootstrap_errors["delta"] / fit.errors["delta"] < 1.6, (fit.bootstrap_errors, fit.errors)
    offsets = 1.0 + 0.08 * np.random.default_rng(5).standard_normal((8, 1))
    scattered = fitting.fit_quadratic_barrier(x, ratio * offsets, error * offsets, bootstrap=200, seed=1)
    assert scattered.bootstrap_errors["delta"] > 1.6 * fit.bootstrap_errors["delta"]
    with pytest.raises(ValueError, match="bootstrap"):
        fitting.fit_linear_barrier(x, ratio[0], error[0], bootstrap=10)
