"""The radial kernel shared by the long-range methods."""

from functools import lru_cache

import jax
import jax.numpy as jnp


def compiled_cache(maxsize):
    """A method's ``compiled(structure)``: the jitted ``structure.__call__``
    ``(positions, charges, strength) -> (forces, potentials, overflow)``, one per structure, the
    ``maxsize`` most recent kept (each holds what its structure captured, such as a mesh kernel)."""

    @lru_cache(maxsize=maxsize)
    def compiled(structure):
        """The jitted evaluation ``(positions, charges, strength) -> (forces, potentials, overflow)``."""
        return jax.jit(structure.__call__)

    return compiled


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


def reciprocal_sqrt(r2):
    """1/sqrt(r2), to a few ulp in float64: a float32 seed refined by two Newton steps
    ``y (3 - r2 y^2)/2`` (each doubles the correct bits: 24 -> 48 -> full precision).

    On a CPU without AVX-512 (this project's AMD EPYC with AVX2) XLA's float64 rsqrt, or a
    sqrt and a divide, is not vectorised inside the fused pair loops: it cost 8 of the 20 ms of
    the screened pairs at N = 5832, and half the direct sum (195 against 91 ms per thesis step);
    the float32 seed and the steps vectorise.
    Arguments must lie in float32's normal range (1e-38 .. 3e38), as every squared distance in
    metres here does.
    """
    if r2.dtype != jnp.float64:
        return jax.lax.rsqrt(r2)
    y = jax.lax.rsqrt(r2.astype(jnp.float32)).astype(r2.dtype)
    half = 0.5 * r2
    y = y * (1.5 - half * y * y)
    return y * (1.5 - half * y * y)


def inverse_power(r2, exponent):
    """r^(-s) from r^2; fast paths for s = 1 (:func:`reciprocal_sqrt`) and s = 2 (pow is ~1.7x
    slower on CPU)."""
    if exponent == 1.0:
        return reciprocal_sqrt(r2)
    if exponent == 2.0:
        return 1.0 / r2
    return r2 ** (-0.5 * exponent)


__all__ = ["floating", "in_precision", "inverse_power", "reciprocal_sqrt"]
