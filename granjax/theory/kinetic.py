"""Homogeneous cooling without long-range forces (thesis secs 4.1-4.2, appendix A.4-A.5).

All functions broadcast over array arguments and can be differentiated.
"""

import jax.numpy as jnp


def g0_contact(volume_fraction):
    """Hard-sphere pair distribution at contact g0(2a) = (1 - nu/2)/(1 - nu)^3 (eq 4.8)."""
    nu = jnp.asarray(volume_fraction, dtype=float)
    return (1.0 - 0.5 * nu) / (1.0 - nu) ** 3


def number_density(volume_fraction, radius):
    """n = nu / (4 pi a^3 / 3) [1/m^3] for equal spheres of radius a [m]."""
    return volume_fraction / (4.0 / 3.0 * jnp.pi * radius**3)


def enskog_frequency(number_density, radius, temperature, volume_fraction):
    """Enskog collision frequency per particle f0_E = 16 n a^2 sqrt(pi) g0(2a) T_g^(1/2) [1/s] (eq 4.12).

    number_density n [1/m^3], radius a [m], temperature T_g [m^2/s^2], volume fraction nu.
    """
    return 16.0 * number_density * radius**2 * jnp.sqrt(jnp.pi) * g0_contact(volume_fraction) * jnp.sqrt(temperature)


def dissipation_rate(frequency, number, restitution, mass, temperature):
    """Energy dissipation rate I = dE_kin/dt = -(N/2) f_E (1 - r^2) m T_g [W] (eqs 4.16, 4.18, 4.20).

    ``frequency`` is the collision frequency per particle that applies: f0_E for Haff's gas,
    f0_E times a correction factor with long-range forces.
    """
    return -0.5 * number * frequency * (1.0 - restitution**2) * mass * temperature


def haff_time_scale(initial_frequency, restitution):
    """Haff time tau [s] in E(t) = E(0) / (1 + t/tau)^2.

    Solving the energy balance dE/dt = -f_E N/2 (1 - r^2) m T_g (eq 4.16, A.26) with
    E = (3/2) N m T_g and f_E ~ T_g^(1/2) gives ``tau = 6 / ((1 - r^2) f0_E(0))``. The thesis prints
    eq 4.14 with 1/2 in place of 1/6; that is inconsistent with its own eq 4.16, and our
    simulations follow 1/6 (see experiments/haff.py).
    """
    return 6.0 / ((1.0 - restitution**2) * initial_frequency)


def _haff_rate(initial_frequency, restitution):
    """1/tau [1/s], which an elastic gas (r = 1, tau infinite) makes 0 rather than a division by zero."""
    return (1.0 - restitution**2) * initial_frequency / 6.0


def haff_energy(time, initial_energy, initial_frequency, restitution):
    """Kinetic energy of the homogeneous cooling state, Haff's law (eq 4.14, with tau above) [J]."""
    return initial_energy / (1.0 + time * _haff_rate(initial_frequency, restitution)) ** 2


def haff_frequency(time, initial_frequency, restitution):
    """Collision frequency of the homogeneous cooling state (eq 4.15, with tau above) [1/s]."""
    return initial_frequency / (1.0 + time * _haff_rate(initial_frequency, restitution))


def dimensionless_dissipation(rate, number, number_density, radius, g_contact, mass, energy):
    """I* = -I / (N n a^2 g(2a) m^(-1/2) E^(3/2)) of Fig 4.9 (sec 4.3.3), density independent.

    ``energy`` is the barrier E_b (or escape energy E_e) [J]; ``g_contact`` the g(2a) in use.
    """
    return -rate / (number * number_density * radius**2 * g_contact * mass**-0.5 * energy**1.5)


def dimensionless_frequency(frequency, number_density, radius, g_contact, mass, energy):
    """f* = f_E / (n a^2 g(2a) m^(-1/2) E^(1/2)) of Fig 4.23, made dimensionless like I*."""
    return frequency / (number_density * radius**2 * g_contact * mass**-0.5 * energy**0.5)


def haff_dimensionless_dissipation(scaled_temperature, restitution):
    """I*0 = 8 sqrt(pi) (1 - r^2) (m T_g/E)^(3/2), the Haff line of Fig 4.9 (no correction)."""
    return 8.0 * jnp.sqrt(jnp.pi) * (1.0 - restitution**2) * scaled_temperature**1.5


def haff_dimensionless_frequency(scaled_temperature):
    """f*0 = 16 sqrt(pi) (m T_g/E)^(1/2), the Haff line of Fig 4.23."""
    return 16.0 * jnp.sqrt(jnp.pi) * scaled_temperature**0.5
