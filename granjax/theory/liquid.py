"""Liquid-state theory of the barrier: the Ornstein-Zernike equation for charged hard spheres.

The elastic gas of chapter 4 in equilibrium is a fluid of hard spheres of diameter 2a that also
repel as ``beta u(r) = x (2a)/r`` outside contact, x = E_b/(m T_g) the thesis's order parameter
(eq 2.9), in a neutralising background (the periodic system that PME and P3M sum). Its contact
value g(2a) sets the collision frequency (eq 4.19), so the ratio g(2a)/g0(2a) is the thesis's
many-body correction for repulsion, fitted in eqs 4.25-4.26. This module predicts it with no
fitted parameter: the Ornstein-Zernike (OZ) equation

    h = c + rho c * h

closed by one of (``g = exp(-beta u + gamma + B)``, gamma = h - c the indirect correlation, B
the bridge function):

* ``"hnc"``, the hypernetted chain, B = 0;
* ``"py"``, Percus-Yevick, ``g = exp(-beta u) (1 + gamma)``;
* ``"rhnc"``, the reference HNC with the hard-sphere bridge of Malijevsky and Labik (Mol. Phys.
  60, 663, 1987) at the packing ``bridge_packing`` (default: the gas's own volume fraction);
* ``"verlet"``, Verlet's hard-sphere closure (Mol. Phys. 41, 183, 1980),
  ``B = -(gamma*^2/2)/(1 + 0.8 gamma*)``, gamma* the short-range part of gamma;
* ``"bpgg"``, the Coulomb bridge of Ballone, Pastore, Galli and Gazzillo (Mol. Phys. 59, 275,
  1986), ``B = (1 + s gamma*)^(1/s) - 1 - gamma*`` with the strength s = ``bridge_strength``
  (default their 15/8; s = 1 is HNC, s = 2 the Martynov-Sarkisov closure), gamma* the indirect
  correlation renormalised as Ng (J. Chem. Phys. 61, 2680, 1974) does for the one-component
  plasma: ``gamma - x erf(r/a_ws)/r``, the Coulomb tail cut at the Wigner-Seitz radius
  a_ws = (3/(4 pi rho))^(1/3), the scale of the correlation hole at any coupling (so gamma* stays
  within [-0.13, 1.6] over nu = 0.01-0.23, x = 0-25, where the closure needs gamma* > -1/s).

Lengths are in units of the diameter 2a. The Coulomb tail is split analytically with an error
function, ``beta u_long = x erf(r)/r`` (its transform ``4 pi x exp(-k^2/4)/k^2`` known in closed
form), and the equation solved for the short-range parts ``c_s = c + beta u_long`` and
``gamma_s = gamma - beta u_long``; with it ``gamma_s(k) = -c_s + c/(1 - rho c)`` stays finite at
k -> 0, where c(k) diverges. Fourier-Bessel transforms are sine transforms on a radial grid
(one FFT each) with r = 2a on a grid point; the contact value g(2a+) is read from the indirect
correlation there, which is continuous through contact. The fixed point is found by Anderson
mixing after a ramp of x from 0, and differentiated implicitly (``jax.custom_vjp``: an adjoint
GMRES solve at the converged solution), so ``jax.grad`` and ``jax.vmap`` reach the volume
fraction, the coupling and the bridge parameters (reverse mode; forward mode, and with it
``jax.hessian``, is not defined).
"""

import math
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import require_choice, require_in_range

CLOSURES = ("hnc", "py", "rhnc", "verlet", "bpgg")
BPGG_STRENGTH = 15.0 / 8.0  # Ballone et al. 1986
_SPLIT = 1.0  # alpha of the erf split, per diameter: erfc(alpha r)/r is 1.5e-12 at r = 5 diameters


@dataclass(frozen=True)
class RadialGrid:
    """The radial grid, static: ``points`` per diameter, out to ``diameters`` diameters.

    r_i = i / points (i = 1 .. M - 1, M = points x diameters); k_j = j pi / diameters. The
    defaults (64 points, 32 diameters) put the contact values within 1e-3 of their grid limit
    at the gas's densities (``tests/test_liquid.py``)."""

    points: int = 64
    diameters: int = 32

    @property
    def size(self):
        return self.points * self.diameters

    @property
    def spacing(self):
        return 1.0 / self.points

    @property
    def r(self):
        return np.arange(1, self.size) * self.spacing

    @property
    def k(self):
        return np.arange(1, self.size) * (math.pi / self.diameters)


def _sine_sums(values):
    """S_j = sum_i values_i sin(pi i j / M), i, j = 1 .. M - 1 (the discrete sine transform of
    type I), through one FFT of the odd extension of length 2M."""
    zero = jnp.zeros(values.shape[:-1] + (1,), values.dtype)
    odd = jnp.concatenate([zero, values, zero, -values[..., ::-1]], axis=-1)
    return -0.5 * jnp.fft.fft(odd).imag[..., 1:values.shape[-1] + 1]


def forward(grid, f):
    """The 3-D Fourier transform of a radial function, f(k) = 4 pi/k int r f(r) sin(k r) dr, on
    the grid's k."""
    return 4.0 * math.pi * grid.spacing / grid.k * _sine_sums(grid.r * f)


def inverse(grid, f_k):
    """The inverse of :func:`forward`: f(r) = 1/(2 pi^2 r) int k f(k) sin(k r) dk."""
    return (math.pi / grid.diameters) / (2.0 * math.pi**2 * grid.r) * _sine_sums(grid.k * f_k)


def hard_sphere_bridge(r, packing):
    """The hard-sphere bridge function B(r) of Malijevsky and Labik (1987) at the packing
    fraction ``packing``, for r >= 1 diameter (zero inside, where a hard core never needs it).

    With s = r - 1: ``B = -[(a1 + a2 s)(s - a3)(s - a4)/(a3 a4)]^2`` for s < a4, and
    ``-[A1 exp(-a5 (s - a4)) sin(A2 (s - a4))/r]^2`` beyond, a1 = eta(1.55707 - 1.85633 eta)/
    (1 - eta)^2, a2 = eta(1.28127 - 1.82134 eta)/(1 - eta), a3 = 0.74480 - 0.93453 eta,
    a4 = 1.17102 - 0.68230 eta, a5 = 0.15975/eta^2, a6 = 2.69757 - 0.86987 eta,
    A2 = pi/(a6 - a4 - 1), A1 = (a1 + a2 a4)(a4 - a3)(a4 + 1)/(A2 a3 a4) (the two branches
    meet with equal slopes at s = a4)."""
    eta = packing
    s = r - 1.0
    a1 = eta * (1.55707 - 1.85633 * eta) / (1.0 - eta) ** 2
    a2 = eta * (1.28127 - 1.82134 * eta) / (1.0 - eta)
    a3 = 0.74480 - 0.93453 * eta
    a4 = 1.17102 - 0.68230 * eta
    a5 = 0.15975 / eta**2
    a6 = 2.69757 - 0.86987 * eta
    wave = math.pi / (a6 - a4 - 1.0)
    amplitude = (a1 + a2 * a4) * (a4 - a3) * (a4 + 1.0) / (wave * a3 * a4)
    near = (a1 + a2 * s) * (s - a3) * (s - a4) / (a3 * a4)
    far = amplitude * jnp.exp(-a5 * jnp.maximum(s - a4, 0.0)) * jnp.sin(wave * (s - a4)) / r
    return jnp.where(s < 0.0, 0.0, -jnp.where(s < a4, near, far) ** 2)


def coulomb_bridge(renormalised, strength):
    """The bridge function of Ballone, Pastore, Galli and Gazzillo (1986),
    ``B = (1 + s gamma*)^(1/s) - 1 - gamma*``, of the renormalised indirect correlation gamma*
    at the strength s (dimensionless). Where ``1 + s gamma* <= 0`` the closure has no real value
    and NaN is returned, so that a solve reaching it reports no solution."""
    base = 1.0 + strength * renormalised
    inside = base > 0.0
    root = jnp.where(inside, base, 1.0) ** (1.0 / strength)
    return jnp.where(inside, root - 1.0 - renormalised, jnp.nan)


def _ion_sphere_tail(r, model):
    """The Coulomb tail x erf(r/a_ws)/r cut at the Wigner-Seitz radius a_ws = (3/(4 pi rho))^(1/3)
    (diameters), which the Coulomb bridge's gamma* leaves out."""
    wigner_seitz = (3.0 / (4.0 * math.pi * model.density)) ** (1.0 / 3.0)
    return model.coupling * jax.scipy.special.erf(r / wigner_seitz) / r


class _Model(NamedTuple):
    """The state point as array leaves: number density rho (per diameter^3), coupling x, the
    hard-sphere bridge's packing and the Coulomb bridge's strength."""

    density: jax.Array
    coupling: jax.Array
    bridge_packing: jax.Array
    bridge_strength: jax.Array


def _potentials(grid, model, core):
    r = jnp.asarray(grid.r)
    x = model.coupling
    short = x * jax.scipy.special.erfc(_SPLIT * r) / r  # beta u - beta u_long
    long = x * jax.scipy.special.erf(_SPLIT * r) / r
    k = jnp.asarray(grid.k)
    long_k = 4.0 * math.pi * x * jnp.exp(-(k / (2.0 * _SPLIT)) ** 2) / k**2
    outside = r >= 1.0 - 0.5 * grid.spacing if core else jnp.ones_like(r, bool)
    return r, short, long, long_k, outside


def _closure_g(closure, model, gamma_s, potentials):
    """g(r) on the grid from the short-range indirect correlation (outside the core; 0 inside),
    given the state's :func:`_potentials`."""
    r, short, long, _, outside = potentials
    if closure == "py":
        g = jnp.exp(-(short + long)) * (1.0 + gamma_s + long)
    else:
        bridge = 0.0
        if closure == "rhnc":
            bridge = hard_sphere_bridge(r, model.bridge_packing)
        elif closure == "verlet":
            bridge = -0.5 * gamma_s**2 / (1.0 + 0.8 * gamma_s)
        elif closure == "bpgg":
            bridge = coulomb_bridge(gamma_s + long - _ion_sphere_tail(r, model), model.bridge_strength)
        g = jnp.exp(-short + gamma_s + bridge)
    return jnp.where(outside, g, 0.0)


def _iterate(closure, grid, core, model, gamma_s):
    """One OZ step: gamma_s -> closure -> c_s -> transform -> gamma_s(k) -> gamma_s."""
    potentials = _potentials(grid, model, core)
    long_k = potentials[3]
    g = _closure_g(closure, model, gamma_s, potentials)
    c_s = g - 1.0 - gamma_s
    if core:
        # c jumps at contact: the grid point on r = 2a carries the mean of its two sides
        contact = grid.points - 1
        c_s = c_s.at[contact].set(0.5 * (c_s[contact] + (-1.0 - gamma_s[contact])))
    c_s_k = forward(grid, c_s)
    c_k = c_s_k - long_k
    rho = model.density
    return inverse(grid, -c_s_k + c_k / (1.0 - rho * c_k))


def _anderson(step, start, *, memory=6, mixing=0.5, tolerance=1e-11, iterations=300):
    """The fixed point of ``step`` by Anderson mixing (Walker and Ni 2011): returns (solution,
    largest residual |step(x) - x|, iterations). A converging state takes 11-17 iterations a
    ramp stage (nu up to 0.152, x up to 25): ``iterations`` leaves a wide margin and bounds the
    time a state without a solution costs."""
    size = start.shape[-1]
    zeros = jnp.zeros((memory, size), start.dtype)

    def body(state):
        x, f_old, g_old, d_f, d_g, count, _ = state
        g = step(x)
        f = g - x
        slot = (count - 1) % memory
        d_f = jnp.where(count > 0, d_f.at[slot].set(f - f_old), d_f)
        d_g = jnp.where(count > 0, d_g.at[slot].set(g - g_old), d_g)
        used = (jnp.arange(memory) < jnp.minimum(count, memory))[:, None]
        a = jnp.where(used, d_f, 0.0)
        gram = a @ a.T + (1e-14 * jnp.trace(a @ a.T) + 1e-300) * jnp.eye(memory)
        theta = jnp.linalg.solve(gram, a @ f)
        x_new = x + mixing * f - (jnp.where(used, d_g, 0.0) - (1.0 - mixing) * a).T @ theta
        return x_new, f, g, d_f, d_g, count + 1, jnp.max(jnp.abs(f))

    def going(state):
        residual, count = state[-1], state[-2]
        return (count == 0) | ((count < iterations) & (residual > tolerance) & jnp.isfinite(residual))

    state = (start, jnp.zeros_like(start), jnp.zeros_like(start), zeros, zeros, 0, jnp.inf)
    x, *_, count, residual = jax.lax.while_loop(going, body, state)
    return x, residual, count


@partial(jax.custom_vjp, nondiff_argnums=(0, 1, 2))
def _fixed_point(closure, grid, core, model, start):
    """gamma_s = T(gamma_s; model) by Anderson mixing from ``start``; differentiated implicitly."""
    return _anderson(lambda y: _iterate(closure, grid, core, model, y), start)[0]


def _fixed_point_forward(closure, grid, core, model, start):
    gamma = _fixed_point(closure, grid, core, model, start)
    return gamma, (model, gamma)


def _fixed_point_backward(closure, grid, core, saved, cotangent):
    """The adjoint of the fixed point: lambda = cotangent + J^T lambda with J = dT/dgamma at the
    solution (one GMRES solve), then the model's cotangent lambda^T dT/dmodel; the start has
    no influence."""
    model, gamma = saved
    _, along_gamma = jax.vjp(lambda y: _iterate(closure, grid, core, model, y), gamma)
    adjoint = jax.scipy.sparse.linalg.gmres(lambda v: v - along_gamma(v)[0], cotangent, tol=1e-12, atol=0.0,
                                            restart=40, maxiter=25)[0]
    _, along_model = jax.vjp(lambda m: _iterate(closure, grid, core, m, gamma), model)
    return along_model(adjoint)[0], jnp.zeros_like(gamma)


_fixed_point.defvjp(_fixed_point_forward, _fixed_point_backward)


def _solve(closure, grid, core, model, ramp):
    """gamma_s at ``model`` and the residual left: a ramp of the coupling from 0 (each stage
    starting from the last, none of them differentiated), then the full coupling."""
    gamma = jnp.zeros(grid.size - 1)
    fixed = jax.lax.stop_gradient(model)
    for stage in range(1, ramp):
        partial_model = fixed._replace(coupling=fixed.coupling * (stage / ramp))
        gamma = _anderson(lambda y, m=partial_model: _iterate(closure, grid, core, m, y), gamma)[0]
    gamma = _fixed_point(closure, grid, core, model, jax.lax.stop_gradient(gamma))
    left = jax.lax.stop_gradient(jnp.max(jnp.abs(_iterate(closure, grid, core, model, gamma) - gamma)))
    return gamma, left


class PairCorrelation(NamedTuple):
    """The OZ solution at one state point (arrays; vmapped calls stack them).

    ``r`` [M-1] in diameters, ``g`` [M-1] the radial distribution function (0 inside the core),
    ``contact`` g(2a+), ``direct`` c(r), ``structure_factor`` S(k) on ``k`` [1/diameter],
    ``residual`` the largest |T(gamma) - gamma| left (converged below 1e-9)."""

    r: jax.Array
    g: jax.Array
    contact: jax.Array
    direct: jax.Array
    k: jax.Array
    structure_factor: jax.Array
    residual: jax.Array


@partial(jax.jit, static_argnums=(0, 1, 2, 3))
def _pair_correlation(closure, grid, core, ramp, density, coupling, bridge_packing, bridge_strength):
    model = _Model(*(jnp.asarray(v, float) for v in (density, coupling, bridge_packing, bridge_strength)))
    gamma_s, left = _solve(closure, grid, core, model, ramp)
    potentials = _potentials(grid, model, core)
    r, _, long, long_k, _ = potentials
    g = _closure_g(closure, model, gamma_s, potentials)
    contact = g[grid.points - 1] if core else jnp.nan
    direct = g - 1.0 - gamma_s - long
    c_k = forward(grid, g - 1.0 - gamma_s) - long_k
    structure = 1.0 / (1.0 - model.density * c_k)
    return PairCorrelation(r, g, contact, direct, jnp.asarray(grid.k), structure, left)


def _concrete(value):
    return not isinstance(value, jax.core.Tracer)


def _check(volume_fraction, coupling, closure, bridge_packing, bridge_strength):
    require_choice("closure", closure, set(CLOSURES))
    if _concrete(volume_fraction):
        require_in_range("volume_fraction", float(np.max(volume_fraction)), 0.0, 0.45, low_open=True)
        require_in_range("volume_fraction", float(np.min(volume_fraction)), 0.0, 0.45, low_open=True)
    if _concrete(coupling):
        if float(np.min(coupling)) < 0.0:
            raise ValueError(f"coupling = {float(np.min(coupling)):g}: attraction (x < 0) has no OZ solution in an "
                             "infinite system (long waves collapse, the Jeans instability); allowed: coupling >= 0")
        require_in_range("coupling", float(np.max(coupling)), 0.0, 200.0)
    if bridge_packing is not None and _concrete(bridge_packing):
        require_in_range("bridge_packing", float(np.max(bridge_packing)), 0.0, 0.5, low_open=True)
    if bridge_strength is not None and _concrete(bridge_strength):
        require_in_range("bridge_strength", float(np.min(bridge_strength)), 1.0, 3.0)
        require_in_range("bridge_strength", float(np.max(bridge_strength)), 1.0, 3.0)


def _require_converged(result, volume_fraction, coupling, closure, allowed="states where the iteration converges"):
    """Raise ValueError naming the state points (broadcast over the result) whose residual is not
    below 1e-9; nothing to check for traced inputs."""
    if not _concrete(result.residual):
        return
    residual = np.asarray(result.residual)
    unsolved = ~(np.isfinite(residual) & (residual < 1e-9))
    if unsolved.any():
        nu, x = (np.broadcast_to(np.asarray(v, float), residual.shape)[unsolved] for v in (volume_fraction, coupling))
        raise ValueError(f"no OZ solution found with closure {closure!r} at volume_fraction = {nu.tolist()}, "
                         f"coupling = {x.tolist()} (residual {np.max(np.where(unsolved, residual, 0)):.3g}); "
                         f"allowed: {allowed}")


def pair_correlation(volume_fraction, coupling, *, closure="hnc", bridge_packing=None, bridge_strength=BPGG_STRENGTH,
                     grid=RadialGrid(), ramp=8, hard_core=True):
    """The radial distribution function g(r) of charged hard spheres from the OZ equation.

    Args:
      volume_fraction: nu, in (0, 0.45]; the number density is rho (2a)^3 = 6 nu/pi.
      coupling: x = E_b/(m T_g) >= 0, the pair energy at contact over the thermal energy:
        beta u(r) = x (2a)/r outside contact.
      closure: one of :data:`CLOSURES` (module doc).
      bridge_packing: the hard-sphere packing of the ``"rhnc"`` bridge (default ``volume_fraction``).
      bridge_strength: the strength s of the ``"bpgg"`` bridge, in [1, 3] (default 15/8).
      grid: a :class:`RadialGrid` (static).
      ramp: stages of the coupling ramp before the final solve (static).
      hard_core: False drops the core (the point one-component plasma; lengths then in the
        units of x, and ``volume_fraction`` still sets rho = 6 nu/pi).
    Returns:
      :class:`PairCorrelation`. Arrays broadcast under ``jax.vmap``; ``jax.grad`` of any of its
      fields reaches the volume fraction, the coupling and the bridge parameters. A state point
      whose iteration does not converge raises ValueError (concrete inputs) or carries its
      residual (traced inputs).
    """
    _check(volume_fraction, coupling, closure, bridge_packing, bridge_strength)
    packing = volume_fraction if bridge_packing is None else bridge_packing
    density = 6.0 * jnp.asarray(volume_fraction, float) / math.pi
    result = _pair_correlation(closure, grid, bool(hard_core), int(ramp), density, coupling, packing, bridge_strength)
    _require_converged(result, volume_fraction, coupling, closure)
    return result


def barrier_ratio(volume_fraction, coupling, *, closure="hnc", bridge_packing=None, bridge_strength=BPGG_STRENGTH,
                  grid=RadialGrid(), ramp=8):
    """g(2a)/g0(2a): the contact value at coupling x over the uncharged gas's, both from the same
    closure and grid (the thesis's correction for repulsion, eqs 4.19, 4.25; dimensionless).

    Arguments as for :func:`pair_correlation`; differentiable in the state and the bridge parameters."""
    bridge = dict(closure=closure, bridge_packing=bridge_packing, bridge_strength=bridge_strength, grid=grid)
    charged = pair_correlation(volume_fraction, coupling, ramp=ramp, **bridge).contact
    neutral = pair_correlation(volume_fraction, 0.0 * jnp.asarray(coupling, float), ramp=1, **bridge).contact
    return charged / neutral


def barrier_correction(volume_fraction, *, closure="hnc", max_coupling=25.0, points=26, bridge_packing=None,
                       bridge_strength=BPGG_STRENGTH, grid=RadialGrid(), ramp=8):
    """The theory's correction factor for repulsion as a function of the coupling x, ready for
    :func:`granjax.theory.cooling_curve`: eq 4.18 with g(2a)/g0(2a) from the OZ equation in place
    of the fitted eqs 4.25-4.26 (the zero-parameter prediction of Fig 4.14).

    The ratio is solved at ``points`` couplings on [0, ``max_coupling``], spaced as the squares of
    evenly spaced numbers (dense at small x, where ln g(2a) bends most; one vmapped solve), and
    interpolated linearly in its logarithm; beyond ``max_coupling`` the last
    interval's slope continues it (ln g(2a) falls nearly linearly in x there, the Arrhenius form
    of eq 4.21). Other arguments as for :func:`pair_correlation`. Returns ``factor(x)``, a
    function of an array of couplings that JAX can trace (inside diffrax's solve). Raises
    ValueError, naming the state, where the iteration finds no solution on the table.
    """
    require_in_range("max_coupling", float(max_coupling), 0.0, 200.0, low_open=True)
    require_in_range("points", int(points), 2, 10_000)
    table = float(max_coupling) * jnp.linspace(0.0, 1.0, int(points)) ** 2
    bridge = dict(closure=closure, bridge_packing=bridge_packing, bridge_strength=bridge_strength, grid=grid)
    charged = jax.vmap(lambda x: pair_correlation(volume_fraction, x, ramp=ramp, **bridge))(table)
    neutral = pair_correlation(volume_fraction, 0.0, ramp=1, **bridge)
    _require_converged(charged, volume_fraction, table, closure,
                       allowed=f"a max_coupling (now {max_coupling:g}) below the first coupling without a solution")
    log_ratio = jnp.log(charged.contact / neutral.contact)
    slope = (log_ratio[-1] - log_ratio[-2]) / (table[-1] - table[-2])

    def factor(coupling):
        coupling = jnp.asarray(coupling, float)
        inside = jnp.interp(coupling, table, log_ratio)
        return jnp.exp(jnp.where(coupling > table[-1], log_ratio[-1] + slope * (coupling - table[-1]), inside))

    return factor


def clustering_threshold(volume_fraction, box, *, closure="hnc", grid=RadialGrid()):
    """The thermal energy over the escape energy, m T_g/E_e, below which an attracting gas in a
    periodic box of edge ``box`` diameters cannot stay homogeneous (dimensionless; the gas
    clusters below it).

    The box's longest wave k_L = 2 pi/box is the first to go unstable. To first order in the
    attraction about the uncharged fluid (the random-phase approximation),
    1/S(k_L) = 1/S_HS(k_L) + 4 pi rho x/k_L^2, which vanishes at x_c = x_J / S_HS(k_L), with
    the box's Jeans threshold x_J = -k_L^2/(4 pi rho)
    (rho = 6 nu/pi per diameter^3) and S_HS the hard-sphere structure factor from the OZ
    equation (``closure``) at coupling 0, interpolated at k_L. Returns -1/x_c. The hard core
    makes a dense gas stiffer against long waves (S_HS < 1), so it clusters at a lower
    m T_g/E_e than the bare Jeans criterion -1/x_J says."""
    require_in_range("box", float(box), 2.0, 2.0 * grid.diameters, low_open=True)
    reference = pair_correlation(volume_fraction, 0.0, closure=closure, grid=grid, ramp=1)
    longest = 2.0 * math.pi / float(box)
    jeans = -(longest**2) / (4.0 * math.pi * 6.0 * float(volume_fraction) / math.pi)
    structure = float(np.interp(longest, np.asarray(reference.k), np.asarray(reference.structure_factor)))
    return -structure / jeans


def excess_energy(result, volume_fraction, coupling):
    """Excess internal energy per particle over the thermal energy, beta U_ex/N =
    (rho/2) int beta u(r) h(r) 4 pi r^2 dr (the background cancels the mean field), from a
    :class:`PairCorrelation` (trapezoid on the grid)."""
    density = 6.0 * jnp.asarray(volume_fraction, float) / math.pi
    r = result.r
    integrand = (coupling / r) * (result.g - 1.0) * 4.0 * math.pi * r**2
    return 0.5 * density * jnp.sum(integrand) * (r[1] - r[0])


__all__ = ["BPGG_STRENGTH", "CLOSURES", "PairCorrelation", "RadialGrid", "barrier_correction", "barrier_ratio",
           "clustering_threshold", "coulomb_bridge", "excess_energy", "forward", "hard_sphere_bridge", "inverse",
           "pair_correlation"]
