"""Cluster and shear instability thresholds of a cooling gas in a periodic box (sec 4.4.6)."""

import jax.numpy as jnp


def optical_length(volume_fraction, box_side, radius):
    """Dimensionless optical length l_opt = nu L/(2a) (sec 4.4.6, footnote 12)."""
    return volume_fraction * box_side / (2.0 * radius)


def instability_restitution(optical_length):
    """Critical restitutions (r_cl, r_sh) for cluster and shear instability (sec 4.4.6, Table 4.4).

    ``r_cl = sqrt(1 - 25 pi^3/(192 l^2))``, ``r_sh = sqrt(1 - 5 pi^3/(144 l^2))``; NaN where the
    radicand is negative (the box is too small for the mode to grow at any dissipation).
    """
    length = jnp.asarray(optical_length, dtype=float)

    def critical(coefficient):
        radicand = 1.0 - coefficient / length**2
        return jnp.where(radicand >= 0.0, jnp.sqrt(jnp.maximum(radicand, 0.0)), jnp.nan)

    return critical(25.0 * jnp.pi**3 / 192.0), critical(5.0 * jnp.pi**3 / 144.0)
