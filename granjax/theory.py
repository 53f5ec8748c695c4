"""Kinetic theory of homogeneous granular gases (thesis ch 4, appendix A), in jax.numpy.

All functions broadcast over array arguments and can be differentiated.
"""

import jax.numpy as jnp


def g0_contact(volume_fraction):
    """Hard-sphere pair distribution at contact g0(2a) = (1 - nu/2)/(1 - nu)^3 (eq 4.8)."""
    nu = jnp.asarray(volume_fraction, dtype=float)
    return (1.0 - 0.5 * nu) / (1.0 - nu) ** 3


def enskog_frequency(number_density, radius, temperature, volume_fraction):
    """Enskog collision frequency per particle f0_E = 16 n a^2 sqrt(pi) g0(2a) T_g^(1/2) [1/s] (eq 4.12).

    number_density n [1/m^3], radius a [m], temperature T_g [m^2/s^2], volume fraction nu.
    """
    return 16.0 * number_density * radius**2 * jnp.sqrt(jnp.pi) * g0_contact(volume_fraction) * jnp.sqrt(temperature)


def haff_time_scale(initial_frequency, restitution):
    """Haff time tau [s] in E(t) = E(0) / (1 + t/tau)^2.

    Solving the energy balance dE/dt = -f_E N/2 (1 - r^2) m T_g (eq 4.16, A.26) with
    E = (3/2) N m T_g and f_E ~ T_g^(1/2) gives ``tau = 6 / ((1 - r^2) f0_E(0))``. The thesis prints
    eq 4.14 with 1/2 in place of 1/6; that is inconsistent with its own eq 4.16, and our
    simulations follow 1/6 (see experiments/haff.py).
    """
    return 6.0 / ((1.0 - restitution**2) * initial_frequency)


def haff_energy(time, initial_energy, initial_frequency, restitution):
    """Kinetic energy of the homogeneous cooling state, Haff's law (eq 4.14, with tau above) [J]."""
    return initial_energy / (1.0 + time / haff_time_scale(initial_frequency, restitution)) ** 2


def haff_frequency(time, initial_frequency, restitution):
    """Collision frequency of the homogeneous cooling state (eq 4.15, with tau above) [1/s]."""
    return initial_frequency / (1.0 + time / haff_time_scale(initial_frequency, restitution))
