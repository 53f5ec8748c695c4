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


def repulsive_correction(barrier_ratio):
    """Two-particle correction of the collision frequency for repulsion, exp(-E_b/(m T_g)) (eq 4.17, A.18).

    ``barrier_ratio`` is the order parameter x = E_b/(m T_g) >= 0.
    """
    return jnp.exp(-jnp.asarray(barrier_ratio, dtype=float))


def attractive_correction(escape_ratio):
    """Two-particle correction for attraction, 2 - exp(-E_e/(m T_g)) (eq 4.27, A.20)."""
    return 2.0 - jnp.exp(-jnp.asarray(escape_ratio, dtype=float))


# Eq 4.26 as fitted in the thesis (Table 4.2, lower part): data to compare with, not constants of
# the simulator; pass your own fit as ``parameters``.
THESIS_BARRIER_FIT = {"a0": 1.00, "b0": 5.468, "c0": 0.628, "a1": 0.065, "b1": 9.002, "c1": 0.790}


def barrier_fit_parameters(volume_fraction, parameters=None):
    """(delta(nu), epsilon(nu)) of the effective-barrier model eq 4.25, from eq 4.26.

    ``delta = a0 exp(-b0 nu^c0)``, ``epsilon = a1 exp(-b1 nu^c1)``; default parameters are the
    thesis's fit (:data:`THESIS_BARRIER_FIT`).
    """
    p = THESIS_BARRIER_FIT if parameters is None else parameters
    nu = jnp.asarray(volume_fraction, dtype=float)
    return p["a0"] * jnp.exp(-p["b0"] * nu ** p["c0"]), p["a1"] * jnp.exp(-p["b1"] * nu ** p["c1"])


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
