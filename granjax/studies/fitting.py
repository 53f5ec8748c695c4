"""Fitting correction factors to measured ratios with optax (thesis secs 4.3.5, 4.4.4; Tables 4.2, 4.3).

Data are ratios ``y = g(2a)/g0(2a)`` or ``f_E/f0_E`` with standard errors, against the order
parameter x (and the volume fraction nu for the global eq 4.26 fit). The fits minimise
``chi^2 = sum ((ln y - ln model)/(err/y))^2`` (the models are exponentials, their logs are
smooth, and relative errors are what the Poisson counts give) with optax's L-BFGS; parameter
uncertainties come from the inverse Hessian of chi^2/2 at the optimum, scaled by the reduced
chi^2 when it exceeds one, and, for data from independent replicas, from a bootstrap over them.
Parameters the data cannot pin (a flat direction of chi^2: the Hessian's eigenvalue below 1e-9
of its largest) are named in ``Fit.undetermined`` and get an infinite error instead of a number
from a singular inverse; parameters held by physics (e.g. delta(0) = 1) can be fixed. The
quality factor q = data/model is that of Figs 4.12, 4.13, 4.24.
"""

from dataclasses import dataclass
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax

from granjax import theory


@dataclass
class Fit:
    """A finished fit: best parameters, their one-sigma errors and the fit statistics."""

    parameters: dict
    errors: dict  #: from the inverse Hessian of chi^2/2 (scaled by chi^2/dof when it exceeds one); 0 if fixed
    chi2: float
    dof: int
    model: Callable  #: model(parameters, x) -> prediction, for quality factors and plots
    bootstrap_errors: dict | None = None  #: standard deviations over replica resamples, if asked for
    undetermined: tuple = ()  #: parameters along flat directions of chi^2 (their errors are inf)

    def quality(self, x, ratio):
        """q = measured ratio / fitted model (Figs 4.12, 4.13, 4.24)."""
        return np.asarray(ratio) / np.asarray(self.model(self.parameters, x))


def combine_replicas(ratio, error):
    """Inverse-variance mean over the replica axis (first) of ratios [R, P]: (ratio [P], error [P])."""
    weight = 1.0 / jnp.asarray(error, float) ** 2
    return jnp.sum(weight * ratio, axis=0) / jnp.sum(weight, axis=0), 1.0 / jnp.sqrt(jnp.sum(weight, axis=0))


FLAT = 1e-9  # Hessian eigenvalue, relative to the largest, below which a direction is not determined


def fit_model(model, initial, x, ratio, error, *, iterations=500, bootstrap=0, seed=0, fixed=None):
    """Least-squares fit of ``model(parameters, x)`` to ratios in log space with optax L-BFGS.

    Args:
      model: ``model(parameters: dict, x) -> prediction`` (positive), jax-traceable.
      initial: dict of starting values (floats).
      x: the abscissa pytree the model takes (e.g. an array or an ``(x, nu)`` tuple).
      ratio, error: [P] measured ratios and their standard errors, or [R, P] per independent
        replica (fitted combined by :func:`combine_replicas`).
      bootstrap: with [R, P] data, the number of replica resamples (R drawn with replacement,
        combined, refitted, all in one vmapped optimisation) whose parameter spread is returned
        as ``bootstrap_errors``: it sees replica-to-replica scatter the stated errors miss.
      fixed: dict of parameter values held fixed (not fitted, error 0), passed to the model
        with the fitted ones.
    """
    replicas = (jnp.asarray(ratio, float), jnp.asarray(error, float))
    ratio, error = combine_replicas(*replicas) if replicas[0].ndim == 2 else replicas
    fixed = dict(fixed or {})
    names = sorted(k for k in initial if k not in fixed)
    # optimise in units of the starting values so that every coordinate is O(1) (epsilon ~ 0.01
    # beside delta ~ 0.5 would otherwise make the first L-BFGS steps overshoot)
    scale = jnp.asarray([abs(float(initial[k])) or 1.0 for k in names])

    def chi2(scaled, ratio, error):
        params = {**fixed, **dict(zip(names, scaled * scale))}
        # a trial step that drives the model to <= 0 (e.g. 1 + epsilon x^2 < 0) must look bad, not NaN
        prediction = jnp.log(jnp.maximum(model(params, x), jnp.finfo(float).tiny))
        return jnp.sum(((jnp.log(ratio) - prediction) * ratio / error) ** 2)

    optimizer = optax.lbfgs()

    def solve(ratio, error):
        objective = lambda vector: chi2(vector, ratio, error)
        value_and_grad = optax.value_and_grad_from_state(objective)

        def step(carry, _):
            vector, state = carry
            value, grad = value_and_grad(vector, state=state)
            updates, state = optimizer.update(grad, state, vector, value=value, grad=grad, value_fn=objective)
            return (optax.apply_updates(vector, updates), state), None

        start = jnp.asarray([float(initial[k]) for k in names]) / scale
        (vector, _), _ = jax.lax.scan(step, (start, optimizer.init(start)), None, length=iterations)
        return vector

    best = jax.jit(solve)(ratio, error)
    value = float(chi2(best, ratio, error))
    dof = max(1, int(ratio.size) - len(names))
    covariance, undetermined = _covariance(0.5 * np.asarray(jax.hessian(chi2)(best, ratio, error)), names)
    covariance = covariance * max(1.0, value / dof) * np.outer(scale, scale)
    spread = None
    if bootstrap:
        if replicas[0].ndim != 2 or replicas[0].shape[0] < 2:
            raise ValueError(f"fit_model: bootstrap = {bootstrap} needs ratios [R, P] from R >= 2 replicas, "
                             f"got shape {tuple(replicas[0].shape)}")
        count = replicas[0].shape[0]
        picks = jax.random.randint(jax.random.PRNGKey(seed), (bootstrap, count), 0, count)
        resampled = jax.vmap(lambda pick: combine_replicas(replicas[0][pick], replicas[1][pick]))(picks)
        draws = np.asarray(jax.jit(jax.vmap(solve))(*resampled) * scale)
        spread = {k: float(np.std(draws[:, i], ddof=1)) for i, k in enumerate(names)}
        spread.update({k: 0.0 for k in fixed})
    best = best * scale
    errors = {k: float(np.sqrt(covariance[i, i])) for i, k in enumerate(names)}
    return Fit({**{k: float(v) for k, v in fixed.items()}, **{k: float(v) for k, v in zip(names, best)}},
               {**{k: 0.0 for k in fixed}, **errors}, value, dof, model, spread, undetermined)


def _covariance(hessian, names):
    """Inverse of the Hessian of chi^2/2 on its determined subspace, and the names of the
    parameters with a weight above 0.1 in a flat direction (their variance is set to inf)."""
    values, vectors = np.linalg.eigh(hessian)
    flat = ~(values > FLAT * max(values.max(), 0.0))
    inverse = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, values))
    covariance = (vectors * inverse) @ vectors.T
    loose = np.any(np.abs(vectors[:, flat]) > 0.1, axis=1) if flat.any() else np.zeros(len(names), bool)
    covariance[loose, :] = covariance[:, loose] = np.inf
    return covariance, tuple(k for k, bad in zip(names, loose) if bad)


def fit_linear_barrier(x, ratio, error, **options):
    """alpha of eq 4.21 (exp(-alpha x)) for one density."""
    return fit_model(lambda p, x: theory.linear_barrier_correction(x, p["alpha"]), {"alpha": 0.5}, x, ratio, error, **options)


def fit_power_barrier(x, ratio, error, **options):
    """beta, gamma of eq 4.24 with alpha = 1, as the thesis fits it (Table 4.2, Fit 2)."""
    return fit_model(lambda p, x: theory.power_barrier_correction(x, 1.0, p["beta"], p["gamma"]),
                     {"beta": 0.5, "gamma": 1.0}, x, ratio, error, **options)


def fit_quadratic_barrier(x, ratio, error, **options):
    """delta, epsilon of eq 4.25 for one density (Table 4.2, Fit 4)."""
    return fit_model(lambda p, x: theory.quadratic_barrier_correction(x, p["delta"], p["epsilon"]),
                     {"delta": 0.5, "epsilon": 0.01}, x, ratio, error, **options)


def fit_barrier_densities(x, volume_fraction, ratio, error, initial=None, **options):
    """The six parameters of eq 4.26 from all densities at once (eq 4.25 with delta(nu), epsilon(nu)).

    ``x``, ``volume_fraction``, ``ratio``, ``error`` are [P] arrays over every point of every
    density. ``initial`` defaults to the thesis's fit (:data:`granjax.theory.THESIS_BARRIER_FIT`).
    """
    def model(p, data):
        x, nu = data
        return theory.quadratic_barrier_correction(x, *theory.barrier_fit_parameters(nu, p))

    start = theory.THESIS_BARRIER_FIT if initial is None else initial
    return fit_model(model, start, (jnp.asarray(x, float), jnp.asarray(volume_fraction, float)), ratio, error,
                     **options)


def fit_attractive_linear(x, ratio, error, **options):
    """alpha of eq 4.31 (1 + alpha x, attraction at small x; Table 4.3)."""
    return fit_model(lambda p, x: theory.attractive_linear_correction(x, p["alpha"]), {"alpha": 0.5}, x, ratio, error,
                     **options)


def arrhenius_slope(x, log_ratio, error=None):
    """alpha of the Arrhenius plot ln(I/I0) = -alpha x (Fig 4.11): weighted least squares through 0.

    Returns (alpha, its standard error). Without errors the points weigh equally and the error
    comes from the residual scatter.
    """
    x = np.asarray(x, float)
    y = np.asarray(log_ratio, float)
    w = np.ones_like(x) if error is None else 1.0 / np.asarray(error, float) ** 2
    alpha = -np.sum(w * x * y) / np.sum(w * x * x)
    if error is None:
        residual = y + alpha * x
        return alpha, float(np.sqrt(np.sum(residual**2) / max(1, x.size - 1) / np.sum(x * x)))
    return alpha, float(1.0 / np.sqrt(np.sum(w * x * x)))


__all__ = ["Fit", "arrhenius_slope", "combine_replicas", "fit_attractive_linear", "fit_barrier_densities", "fit_linear_barrier",
           "fit_model", "fit_power_barrier", "fit_quadratic_barrier"]
