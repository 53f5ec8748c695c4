"""Observables of a particle state (jit-able) and of recorded time series (numpy).

Thesis sec 4.1: the granular temperature is the velocity variance per degree of freedom with
the mean flow removed, mass weighted (eq 4.2); it reduces to eq 4.3 when the mean flow is zero.
"""

import jax.numpy as jnp
import numpy as np


def kinetic_energy(velocity, mass):
    """Total kinetic energy sum_i m_i v_i^2 / 2 [J]; velocity [N, 3] m/s, mass [N] kg."""
    return 0.5 * jnp.sum(mass[:, None] * velocity**2)


def momentum(velocity, mass):
    """Total momentum sum_i m_i v_i, shape [3] [kg m/s]."""
    return jnp.sum(mass[:, None] * velocity, axis=0)


def granular_temperature(velocity, mass):
    """Granular temperature T_g [m^2/s^2] of eq 4.2 (f = 3 degrees of freedom).

    ``T_g = (1/(3 <m>)) sum_i (m_i/N) |v_i - u|^2`` with the mass-weighted mean flow ``u``;
    ``<m> T_g`` is the thermal energy per degree of freedom [J].
    """
    n = velocity.shape[0]
    mean_mass = jnp.mean(mass)
    flow = momentum(velocity, mass) / jnp.sum(mass)
    return jnp.sum(mass[:, None] * (velocity - flow) ** 2) / (3.0 * n * mean_mass)


def collision_frequency(time, collisions, number):
    """Collision frequency per particle f = (2/N) dC/dt (eq 4.13) from cumulative counts.

    Args:
      time: [T] record times [s]; collisions: [..., T] cumulative onsets C(t); number: N.
    Returns:
      (midpoint times [T-1], f [..., T-1] in 1/s), finite differences between records.
    """
    time = np.asarray(time, float)
    collisions = np.asarray(collisions, float)
    dt = np.diff(time)
    return 0.5 * (time[1:] + time[:-1]), 2.0 / number * np.diff(collisions, axis=-1) / dt


def dissipation_rate(time, kinetic_energy):
    """Dissipation rate I = dE_kin/dt [W] (eq 4.16) by finite differences between records.

    Returns (midpoint times [T-1], I [..., T-1]); I < 0 while the gas cools. Noise grows as the
    record interval shrinks, so choose records a few collision times apart.
    """
    time = np.asarray(time, float)
    energy = np.asarray(kinetic_energy, float)
    return 0.5 * (time[1:] + time[:-1]), np.diff(energy, axis=-1) / np.diff(time)
