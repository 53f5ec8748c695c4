"""The radial kernel shared by the long-range methods."""

import math
from collections import OrderedDict
from functools import lru_cache

import jax
import jax.numpy as jnp

from granjax.runtime import compiler


def compiled_cache(maxsize):
    """A method's ``compiled(structure)``: the jitted ``structure.__call__``
    ``(positions, charges, strength) -> (forces, potentials, overflow)``, one per structure, the
    ``maxsize`` most recent kept (each holds what its structure captured, such as a mesh kernel)."""

    @lru_cache(maxsize=maxsize)
    def compiled(structure):
        """The jitted evaluation ``(positions, charges, strength) -> (forces, potentials, overflow)``."""
        return compiler.jit(structure.__call__)

    return compiled


@lru_cache(maxsize=16)
def _compiled_term(term):
    """The jitted call of a run term (:mod:`granjax.forces.term`), one per term."""
    return compiler.jit(term.__call__)


class KeptTerms:
    """The run terms (:class:`granjax.forces.term.LongRangeTerm`) a public force function built,
    each with the state a run would carry (P3M's and PME's short-range pair list), kept per call
    signature (``key``: the shapes, box and settings that fix the term). A call repeated with
    the same shapes evaluates the kept term, compiled once, exactly as a run's step does, and
    costs what the step's evaluation costs. A kept term whose cells or list overflow at new
    positions (the flag it returns) is built again for them: no pair is dropped.
    """

    def __init__(self, maxsize=8):
        self.maxsize = maxsize
        self._kept = OrderedDict()

    def evaluate(self, key, build, positions, charges, strength):
        """(forces [N, 3], potential energy [J]) of the term kept under ``key``, or of
        ``build()`` (a new term for these positions) when none is kept or it overflows."""
        positions = jnp.asarray(positions, dtype=float)
        charges = jnp.asarray(charges, dtype=float)
        if key in self._kept:
            term, state = self._kept[key]
            force, energy, overflow, state = _compiled_term(term)(positions, charges, strength, state)
            if not bool(overflow):
                self._kept[key] = (term, state)
                self._kept.move_to_end(key)
                return force, energy
        term = build()
        states = term.initial_state(positions[None])
        state = None if states is None else jax.tree_util.tree_map(lambda leaf: leaf[0], states)
        force, energy, _, state = _compiled_term(term)(positions, charges, strength, state)
        self._kept[key] = (term, state)
        while len(self._kept) > self.maxsize:
            self._kept.popitem(last=False)
        return force, energy

    def terms(self):
        """The kept terms, least recently used first."""
        return [term for term, _ in self._kept.values()]

    def clear(self):
        """Forget every kept term (the next call builds afresh)."""
        self._kept.clear()


def floating(x, like=None):
    """``x`` as a JAX array in the floating dtype of ``like`` (an array), else its own floating
    dtype (float64 for integers and Python numbers): float32 inputs stay float32."""
    x = jnp.asarray(x)
    if like is not None:
        return x.astype(like.dtype)
    return x if jnp.issubdtype(x.dtype, jnp.floating) else x.astype(float)


def in_precision(evaluate, precision, positions, charges, strength):
    """``evaluate(positions, charges, strength)`` with all three cast to ``precision``
    ("float64" | "float32"), and its array results cast back to the caller's precision."""
    caller = floating(positions).dtype
    dtype = jnp.dtype(precision)
    results = evaluate(jnp.asarray(positions, dtype), jnp.asarray(charges, dtype), jnp.asarray(strength, dtype))
    return tuple(r.astype(caller) if jnp.issubdtype(r.dtype, jnp.floating) else r for r in results)


@jax.custom_jvp
def reciprocal_sqrt(r2):
    """1/sqrt(r2), to 8e-16 relative in float64: the exponent-halving bit seed (Lomont's float64
    constant 0x5FE6EB50C7B537A9, 3.4 % off at worst) refined by a cubic and a quadratic step of
    the series ``y (1 + e/2 + 3e^2/8 + 5e^3/16)``, e = 1 - r2 y^2 (the relative error goes
    3.4e-2 -> 1.3e-5 -> ulp). Its derivative is -y^3/2 from the value itself, to the value's
    accuracy (differentiated through the steps it was 2e-13 off: the seed is a constant to JAX).

    On a CPU without AVX-512 (this project's AMD EPYC with AVX2) XLA emits neither a vector
    float64 rsqrt nor a vector sqrt and divide inside the fused pair loops, and its float32
    rsqrt -- the seed used before -- is one scalar, branching routine per lane (the special
    cases of zero, infinity and subnormals). The integer seed is two vector instructions: the
    direct sum went from 1.88 to 1.19 ns per pair at N = 5832 (same process). The two series
    steps take 11 multiplies and FMAs where four Newton steps ``y (3 - r2 y^2)/2`` took 13 for
    the same accuracy, and the seed's shift is logical (AVX2 has no 64-bit arithmetic shift; r2's
    sign bit is 0): the minimum-image direct sum 1.12 -> 1.05 ns a pair at N = 5832.
    Arguments must lie in [1e-307, 1.8e308] (half of the argument must stay a normal number:
    XLA flushes subnormals to zero); every squared distance in metres that is not masked does.
    float32 keeps XLA's rsqrt, which was as fast as a float32 bit seed (8 lanes).
    """
    if r2.dtype != jnp.float64:
        return jax.lax.rsqrt(r2)
    bits = jax.lax.bitcast_convert_type(r2, jnp.int64)
    halved = jax.lax.shift_right_logical(bits, jnp.int64(1))
    y = jax.lax.bitcast_convert_type(jnp.int64(0x5FE6EB50C7B537A9) - halved, jnp.float64)
    e = 1.0 - (r2 * y) * y  # r2 y first: y^2 underflows near r2 = 1e308
    y = y + (y * e) * (0.5 + e * (0.375 + 0.3125 * e))
    e = 1.0 - (r2 * y) * y
    return y + (y * e) * (0.5 + 0.375 * e)


@reciprocal_sqrt.defjvp
def _reciprocal_sqrt_jvp(primals, tangents):
    y = reciprocal_sqrt(primals[0])
    return y, -0.5 * y * y * y * tangents[0]


def gaussian(x):
    """exp(-x^2) for float64 ``x``, to 3e-10 relative where it exceeds 1e-300 (clamped at
    exp(-700) beyond): ``2^n e^f`` with n = round(-x^2 / ln 2), |f| <= ln(2)/2, e^f by its
    Taylor polynomial of degree 8 and 2^n written into the exponent bits.

    For the screened pair loops, whose erfc (Abramowitz & Stegun 7.1.26) is good to 1.5e-7
    anyway: XLA's float64 exp is a rational approximation with a divide and range checks, and
    this made the screened pair sum 1.16x faster at N = 5832 (8.6 against 10.0 ms, same
    process). The integer n reaches the exponent through the bits of n + 1.5 x 2^52, an
    addition fast-math cannot fold away (it rounds nothing: n is already an integer); AVX2 has
    no vector float64-to-int64 conversion. float32 keeps XLA's exp.
    """
    if x.dtype != jnp.float64:
        return jnp.exp(-x * x)
    y = jnp.maximum(-x * x, -700.0)
    n = jnp.round(y * (1.0 / math.log(2.0)))
    f = y - n * _LN2_HIGH - n * _LN2_LOW
    series = 1.0 / math.factorial(8)
    for k in range(7, -1, -1):
        series = series * f + 1.0 / math.factorial(k)
    bits = (jax.lax.bitcast_convert_type(n + 1.5 * 2.0**52, jnp.int64) + 1023) << 52
    return series * jax.lax.bitcast_convert_type(bits, jnp.float64)


# ln 2 split so that n ln 2 is exact in the high part for |n| < 2^20 (Cody & Waite)
_LN2_HIGH = 0.6931471803691238
_LN2_LOW = 1.9082149292705877e-10


def erfc_from_gaussian(x, gauss):
    """erfc(x) for x >= 0 from ``gauss`` = exp(-x^2), Abramowitz & Stegun 7.1.26 (absolute error
    < 1.5e-7): cheaper than ``jax.scipy.special.erfc`` in a pair loop that needs exp(-x^2) anyway."""
    t = 1.0 / (1.0 + 0.3275911 * x)
    return t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429)))) * gauss


def screened_pair(r2, coupling, alpha, *, exact=False):
    """The real-space Ewald pair (s = 1): ``(g, phi)`` at squared distances ``r2`` (> 0) [m^2] with
    couplings ``coupling`` = k c_i c_j, where phi = -k c_i c_j erfc(alpha r)/r [J] and the force on
    i is ``g d`` [N] for the separation d = r_i - r_j, g = phi'(r)/r.

    ``exact=True`` (the reference Ewald sums) takes JAX's sqrt, exp and erfc; otherwise the pair
    loop's own :func:`reciprocal_sqrt`, :func:`gaussian` and :func:`erfc_from_gaussian` (1.5e-7
    absolute in erfc), for the methods whose tolerances are 1e-5 or looser."""
    if exact:
        inverse = 1.0 / jnp.sqrt(r2)
        x = alpha * (r2 * inverse)
        gauss = jnp.exp(-x * x)
        erfc = jax.scipy.special.erfc(x)
    else:
        inverse = reciprocal_sqrt(r2)
        x = alpha * (r2 * inverse)
        gauss = gaussian(x)
        erfc = erfc_from_gaussian(x, gauss)
    potential = -coupling * erfc * inverse
    g = (potential - coupling * gauss * (2.0 * alpha / math.sqrt(math.pi))) * (inverse * inverse)
    return g, potential


def inverse_power(r2, exponent):
    """r^(-s) from r^2; fast paths for s = 1 (:func:`reciprocal_sqrt`) and s = 2 (pow is ~1.7x
    slower on CPU)."""
    if exponent == 1.0:
        return reciprocal_sqrt(r2)
    if exponent == 2.0:
        return 1.0 / r2
    return r2 ** (-0.5 * exponent)


def inverse_square(inverse, r2, exponent):
    """1/r^2 from r^-s = ``inverse`` for s = 1 and 2 (a product or the value itself: a divide
    would be the slowest instruction of a pair loop), else from ``r2``."""
    if exponent == 1.0:
        return inverse * inverse
    return inverse if exponent == 2.0 else 1.0 / r2


__all__ = ["KeptTerms", "compiled_cache", "erfc_from_gaussian", "floating", "gaussian", "in_precision", "inverse_power", "inverse_square", "reciprocal_sqrt",
           "screened_pair"]
