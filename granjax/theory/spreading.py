"""Viscous spreading of a thin ring (thesis sec 5.3): eq 5.16 by the method of lines, with diffrax.

With ``s = R/R_0``, the viscosity ansatz ``nu* = nu_0 s^alpha tau^beta`` (eq 5.15) and the viscous
time ``theta = 12 nu_0 t / R_0^2``, the optical depth obeys (eq 5.16)

    d tau/d theta = 1/(4 s) d/ds [ s^(1/2) d/ds ( s^(alpha + 1/2) tau^(beta + 1) ) ].

We solve it in the thesis's coordinate ``x = sqrt(s)`` (Figs 5.6, 5.7) by finite volumes: cells
of a uniform x grid hold ``tau_i``, the conserved mass of a cell is ``tau_i W_i`` with
``W_i = int tau-weight s ds = (x_+^4 - x_-^4)/2``, and the flux through a face is
``F = s^(1/2) dg/ds = (1/2) dg/dx`` with ``g = s^(alpha + 1/2) max(tau, 0)^(beta + 1)``:

    W_i d tau_i/d theta = (F_(i+1/2) - F_(i-1/2)) / 4,       F = 0 at both ends.

The fluxes telescope, so the ring's mass (eq 5.20) is conserved to rounding; clamping tau at zero
inside g keeps the degenerate (beta > 0) diffusion from driving tau negative. The diffusion form
eq 5.19 is the same equation in ``u = s^(alpha + 1/2) tau^(beta + 1)``.

For alpha = beta = 0 (constant viscosity) Pringle's (1981) Green's function, the thesis's ref
[100], is the exact solution (:func:`pringle_solution`), and tests/test_spreading.py holds the
solver to it.
"""

from typing import NamedTuple

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
from scipy import special

from granjax._validation import require_in_range


class Spreading(NamedTuple):
    """Solution of eq 5.16 on a grid.

    x: [X] cell centres in x = sqrt(R/R_0); edges: [X+1] cell faces; theta: [T] viscous times;
    optical_depth: [T, X] tau(x, theta); mass: [T] the conserved integral int tau s ds.
    """

    x: np.ndarray
    edges: np.ndarray
    theta: np.ndarray
    optical_depth: np.ndarray
    mass: np.ndarray


def cell_weights(edges):
    """W_i = int s ds over cell i = (x_+^4 - x_-^4)/2 (s = x^2): tau_i W_i is the cell's mass."""
    edges = jnp.asarray(edges, dtype=float)
    return 0.5 * (edges[1:] ** 4 - edges[:-1] ** 4)


def spreading_rate(optical_depth, edges, alpha, beta):
    """d tau_i / d theta of eq 5.16 (finite volumes, zero flux at both ends)."""
    x = 0.5 * (edges[1:] + edges[:-1])
    g = x ** (2.0 * alpha + 1.0) * jnp.maximum(optical_depth, 0.0) ** (beta + 1.0)
    flux = 0.5 * jnp.diff(g) / jnp.diff(x)
    flux = jnp.concatenate([jnp.zeros(1), flux, jnp.zeros(1)])
    return 0.25 * jnp.diff(flux) / cell_weights(edges)


def spread(optical_depth, edges, theta, *, alpha=0.0, beta=0.0, rtol=1e-8, atol=1e-12):
    """Evolve tau(x, 0) = ``optical_depth`` on cells ``edges`` (in x) to the viscous times ``theta``.

    Args:
      optical_depth: [X] initial tau in each cell (dimensionless).
      edges: [X+1] increasing cell faces in x = sqrt(R/R_0), x > 0.
      theta: [T] viscous times >= 0 to return (eq 5.16's time; eq 5.25 maps real time to it).
      alpha, beta: exponents of the viscosity ansatz eq 5.15 (beta >= 0).
      rtol, atol: tolerances of the adaptive solver (Tsit5; the diffusive stability limit, not
        accuracy, sets its steps on fine grids, which is still faster here than an implicit solve
        with a dense Jacobian).

    Returns a :class:`Spreading`.
    """
    edges = np.asarray(edges, dtype=float)
    require_in_range("edges", edges, 0.0, low_open=True)
    if np.any(np.diff(edges) <= 0.0):
        raise ValueError("edges must increase strictly")
    require_in_range("optical_depth", optical_depth, 0.0)
    require_in_range("theta", theta, 0.0)
    require_in_range("beta", beta, 0.0)
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    tau0 = jnp.asarray(optical_depth, dtype=float)
    solution = _solve(tau0, jnp.asarray(edges), jnp.asarray(theta), float(alpha), float(beta), rtol, atol)
    tau = np.asarray(solution)
    weights = np.asarray(cell_weights(edges))
    return Spreading(0.5 * (edges[1:] + edges[:-1]), edges, theta, tau, tau @ weights)


def _solve(tau0, edges, theta, alpha, beta, rtol, atol):
    term = diffrax.ODETerm(lambda t, y, args: spreading_rate(y, edges, alpha, beta))
    solution = diffrax.diffeqsolve(
        term, diffrax.Tsit5(), t0=0.0, t1=theta[-1], dt0=1e-6, y0=tau0,
        saveat=diffrax.SaveAt(ts=theta), stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        max_steps=1_000_000,
    )
    return solution.ys


def pringle_solution(s, theta):
    """Pringle's (1981) constant-viscosity ring, the exact solution of eq 5.16 for alpha = beta = 0.

    tau(s, theta) = theta^-1 s^(-1/4) exp(-(1 + s^2)/theta) I_(1/4)(2 s/theta), normalised so that
    int tau s ds = 1/2 (a delta ring at s = 1 when theta -> 0); theta = 12 nu t / R_0^2.
    """
    s = np.asarray(s, dtype=float)
    z = 2.0 * s / theta
    # I_(1/4)(z) e^(-(1+s^2)/theta) = ive(z) e^(z - (1+s^2)/theta) = ive(z) e^(-(1-s)^2/theta)
    return special.ive(0.25, z) * np.exp(-((1.0 - s) ** 2) / theta) / (theta * s**0.25)


def radial_moments(x, optical_depth, edges=None):
    """Normalised radial moments of the ring (eqs 5.21-5.24) in units of R_0: (mu1, mu2, variance).

    mu^(i) = int R^i R tau dR / int R tau dR with R = R_0 x^2 (eq 5.22 divided by mu^(0)), the
    integrals taken over the cells (``edges``) or, without them, by the trapezoidal rule in x.
    """
    x = np.asarray(x, dtype=float)
    tau = np.asarray(optical_depth, dtype=float)
    if edges is not None:
        edges = np.asarray(edges, dtype=float)
        weight = np.asarray(cell_weights(edges))
    else:
        weight = np.gradient(x) * 2.0 * x**3
    s = x**2
    norm = tau @ weight
    mu1 = (tau @ (weight * s)) / norm
    mu2 = (tau @ (weight * s**2)) / norm
    return mu1, mu2, mu2 - mu1**2


def viscous_time(time, temperature, ring_radius, angular_frequency, *, viscosity_constant=0.15, literal=False):
    """theta(t) of eq 5.25 from the granular temperature history T_g(t) [m^2/s^2] at R_0.

    nu_0(t) = 3 k_nu T_g(t) / Omega(R_0) (k_nu ~ 0.15, eq 5.6). Since nu_0 changes with time,
    the viscous time is theta = (12 / R_0^2) int_0^t nu_0 dt' (cumulative trapezoid), the change
    of variable that turns eq 5.14 into eq 5.16. ``literal=True`` returns the thesis's eq 5.25,
    12 nu_0(t) t / R_0^2, which equals it only for constant T_g.
    """
    time = np.asarray(time, dtype=float)
    nu0 = 3.0 * viscosity_constant * np.asarray(temperature, dtype=float) / angular_frequency
    if literal:
        return 12.0 * nu0 * time / ring_radius**2
    steps = 0.5 * (nu0[1:] + nu0[:-1]) * np.diff(time)
    return 12.0 / ring_radius**2 * np.concatenate([[0.0], np.cumsum(steps)])


def fit_temperature_growth(orbits, temperature_ratio, power):
    """Least-squares (a0, a1) of eq 5.26, T_g(t)/T_g(0) = a0 (t/T_Kep) + a1 (t/T_Kep)^P.

    The thesis uses P = 2 for r >= 0.8 and P = 0.5 below. Note that eq 5.26 has no constant term,
    so it cannot pass through T_g(0)/T_g(0) = 1; we fit it as printed, over the points given.
    """
    orbits = np.asarray(orbits, dtype=float)
    design = np.stack([orbits, orbits**power], axis=1)
    coefficients, *_ = np.linalg.lstsq(design, np.asarray(temperature_ratio, dtype=float), rcond=None)
    return tuple(float(c) for c in coefficients)


_solve = jax.jit(_solve, static_argnums=(3, 4, 5, 6))

__all__ = [
    "Spreading",
    "cell_weights",
    "fit_temperature_growth",
    "pringle_solution",
    "radial_moments",
    "spread",
    "spreading_rate",
    "viscous_time",
]
