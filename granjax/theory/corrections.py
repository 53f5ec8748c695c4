"""Correction factors of the collision frequency for 1/r forces (thesis secs 2.2, 4.3-4.4, appendix A).

A correction factor multiplies the Enskog frequency, f_E = f0_E * factor(x), and with it the
dissipation rate (eqs 4.17, 4.20, 4.27). Its argument is the order parameter
``x = E/(m T_g)``: the barrier E_b (repulsion) or escape energy E_e (attraction) over the thermal
energy. The two-particle factors are exact in the dilute limit (appendix A.6); the effective-barrier
models are the thesis's empirical many-body corrections, with its fitted parameters kept as data
(``THESIS_*``) to compare against, never as constants of the simulator.
"""

import jax.numpy as jnp
from jax.scipy.special import erfc


def contact_energy(strength, charge, radius):
    """Pair potential energy at contact |k c^2|/(2a) [J] of equal particles (sec 2.2, eqs 2.9, 2.10).

    This is E_b for repulsion (k < 0) and E_e for attraction (k > 0); ``strength`` is k of eq 2.1,
    ``charge`` c, ``radius`` a [m].
    """
    return jnp.abs(strength) * charge**2 / (2.0 * radius)


def order_parameter(energy, mass, temperature):
    """x = E/(m T_g): contact energy over thermal energy (dimensionless)."""
    return energy / (mass * temperature)


def _x(order_parameter):
    return jnp.asarray(order_parameter, dtype=float)


def repulsive_correction(order_parameter):
    """Two-particle factor for repulsion exp(-x), x = E_b/(m T_g) (eqs 4.17, A.18)."""
    return jnp.exp(-_x(order_parameter))


def attractive_correction(order_parameter):
    """Two-particle factor for attraction 2 - exp(-x), x = E_e/(m T_g) (eqs 4.27, A.20)."""
    return 2.0 - jnp.exp(-_x(order_parameter))


def repulsive_correction_taylor(order_parameter):
    """Eq A.19, exp(-x) to second order: 1 - x + x^2/2 (v_nb^2/(2 T_g) = x)."""
    x = _x(order_parameter)
    return 1.0 - x + 0.5 * x**2


def attractive_correction_taylor(order_parameter):
    """Eq A.21, 2 - exp(-x) to second order: 1 + x - x^2/2."""
    x = _x(order_parameter)
    return 1.0 + x - 0.5 * x**2


def repulsive_correction_erf(order_parameter):
    """Eq A.29: the flux speed reduced by the barrier, exp(-A^2) + A sqrt(pi) (erf(A) - 1), A^2 = x.

    Written with erfc so that large x loses no digits to cancellation.
    """
    a = jnp.sqrt(_x(order_parameter))
    return jnp.exp(-a**2) - a * jnp.sqrt(jnp.pi) * erfc(a)


def attractive_correction_erf(order_parameter):
    """Eq A.30: the flux speed raised by the attraction, 2 - exp(-B^2) - B sqrt(pi) (erf(B) - 1), B^2 = x."""
    b = jnp.sqrt(_x(order_parameter))
    return 2.0 - jnp.exp(-b**2) + b * jnp.sqrt(jnp.pi) * erfc(b)


# Table 4.1: alpha(nu) = exp(-a nu - b nu^c) fitted to the Arrhenius slopes of Fig 4.11.
THESIS_ALPHA_FITS = {"A": {"a": 8.00, "b": 1.00, "c": 0.25}, "B": {"a": 0.00, "b": 6.65, "c": 0.68}}

# Table 4.2, upper part, per density: Fit 1 (Arrhenius slope, eq 4.21), Fit 2 (eq 4.24 with
# alpha = 1), Fit 3 (eq 4.21 on g(2a) ratios), Fit 4 (eqs 4.25/4.26).
THESIS_TABLE_4_2 = {
    0.152: {"alpha_1": 0.16, "beta": 0.811, "gamma": 1.033, "alpha_3": 0.14, "delta": 0.187, "epsilon": 0.0085},
    0.076: {"alpha_1": 0.34, "beta": 0.677, "gamma": 1.057, "alpha_3": 0.28, "delta": 0.336, "epsilon": 0.0201},
    0.038: {"alpha_1": 0.46, "beta": 0.535, "gamma": 1.088, "alpha_3": 0.43, "delta": 0.500, "epsilon": 0.0331},
    0.010: {"alpha_1": 0.77, "beta": 0.340, "gamma": 1.150, "alpha_3": 0.66, "delta": 0.736, "epsilon": 0.0514},
}

# Table 4.3: linear-regime slopes, repulsive alpha_b (eq 4.21 over x = 0..1) and attractive
# alpha_e (eq 4.31 over x = 0..0.15); None where the thesis gives none (alpha_e(0.010) is "~1").
THESIS_TABLE_4_3 = {
    0.152: {"alpha_b": 0.21, "alpha_e": 0.32}, 0.114: {"alpha_b": None, "alpha_e": 0.45},
    0.076: {"alpha_b": 0.35, "alpha_e": 0.75}, 0.038: {"alpha_b": 0.48, "alpha_e": None},
    0.010: {"alpha_b": 0.74, "alpha_e": 1.0},
}

# Eq 4.26 as fitted in the thesis (Table 4.2, lower part).
THESIS_BARRIER_FIT = {"a0": 1.00, "b0": 5.468, "c0": 0.628, "a1": 0.065, "b1": 9.002, "c1": 0.790}


def arrhenius_alpha(volume_fraction, parameters="B"):
    """alpha(nu) = exp(-a nu - b nu^c) = E_eff/E_b (eq 4.22).

    ``parameters`` is a dict with a, b, c or the name of a Table 4.1 fit ("A" with, "B" without
    the Scheffler & Wolf data).
    """
    p = THESIS_ALPHA_FITS[parameters] if isinstance(parameters, str) else parameters
    nu = jnp.asarray(volume_fraction, dtype=float)
    return jnp.exp(-p["a"] * nu - p["b"] * nu ** p["c"])


def barrier_fit_parameters(volume_fraction, parameters=None):
    """(delta(nu), epsilon(nu)) of the effective-barrier model eq 4.25, from eq 4.26.

    ``delta = a0 exp(-b0 nu^c0)``, ``epsilon = a1 exp(-b1 nu^c1)``; default parameters are the
    thesis's fit (:data:`THESIS_BARRIER_FIT`).
    """
    p = THESIS_BARRIER_FIT if parameters is None else parameters
    nu = jnp.asarray(volume_fraction, dtype=float)
    return p["a0"] * jnp.exp(-p["b0"] * nu ** p["c0"]), p["a1"] * jnp.exp(-p["b1"] * nu ** p["c1"])


def linear_barrier_correction(order_parameter, alpha):
    """exp(-alpha x): an effective barrier E_eff = alpha E_b (eq 4.21)."""
    return jnp.exp(-alpha * _x(order_parameter))


def power_barrier_correction(order_parameter, alpha, beta, gamma):
    """exp(-alpha x) exp(beta x^gamma) (eq 4.24; the thesis fits it with alpha = 1)."""
    x = _x(order_parameter)
    return jnp.exp(-alpha * x + beta * x**gamma)


def quadratic_barrier_correction(order_parameter, delta, epsilon):
    """exp(-delta x) (1 + epsilon x^2) (eq 4.25), with (delta, epsilon) e.g. from eq 4.26."""
    x = _x(order_parameter)
    return jnp.exp(-delta * x) * (1.0 + epsilon * x**2)


def attractive_linear_correction(order_parameter, alpha):
    """1 + alpha x, the small-x form of 2 - exp(-alpha x) for attraction (eq 4.31, Table 4.3)."""
    return 1.0 + alpha * _x(order_parameter)


def screening_parameter(order_parameter, volume_fraction):
    """kappa 2a = 2 sqrt(6 nu x): the contact distance in Debye lengths (beyond the thesis, SPEC sec 7).

    Debye-Hueckel for the 1/r gas: ``kappa^2 = 4 pi n |k| c^2/(m T_g)``; with
    ``|k| c^2 = 2 a x m T_g`` and ``n = 3 nu/(4 pi a^3)`` this is ``kappa a = sqrt(6 nu x)``.
    """
    return 2.0 * jnp.sqrt(6.0 * jnp.asarray(volume_fraction, dtype=float) * _x(order_parameter))


def screened_correction(order_parameter, volume_fraction):
    """Repulsive factor with the Debye-Hueckel screened barrier, exp(-x/(1 + 2 kappa a)), no fit parameter.

    The linearised Poisson-Boltzmann potential around a sphere that others cannot enter closer
    than 2a (the Debye-Hueckel result with an exclusion radius) lowers the pair energy at contact by
    ``1/(1 + kappa 2a)``; the collision rate follows g(2a) (eq 4.23). It tends to exp(-x) for
    nu x -> 0 and gives the density-dependent effective barrier the thesis fits with eqs 4.21-4.26.
    """
    x = _x(order_parameter)
    return jnp.exp(-x / (1.0 + screening_parameter(x, volume_fraction)))
