"""The radial kernel shared by the long-range methods."""

import jax


def inverse_power(r2, exponent):
    """r^(-s) from r^2; exact fast paths for s = 1 (rsqrt) and s = 2 (pow is ~1.7x slower on CPU)."""
    if exponent == 1.0:
        return jax.lax.rsqrt(r2)
    if exponent == 2.0:
        return 1.0 / r2
    return r2 ** (-0.5 * exponent)


__all__ = ["inverse_power"]
