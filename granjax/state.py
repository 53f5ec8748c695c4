"""Particle state: one pytree that the integrator steps and the checkpoints store."""

import jax
import jax.numpy as jnp

from granjax._jax_md import dataclasses
from granjax._validation import require_finite, require_in_range


@dataclasses.dataclass
class ParticleState:
    """State of N spheres at one instant.

    Attributes:
      position: [N, 3] centres [m].
      velocity: [N, 3] velocities [m/s].
      force: [N, 3] total force at ``position`` [N] (velocity Verlet reuses it).
      radius: [N] radii a_i [m].
      mass: [N] masses m_i [kg].
      charge: [N] long-range "charges" c_i (c_i = m_i for gravity-like scenes).
      time: simulated time since the start of production [s].
      step: number of production steps taken.
      collisions: cumulative number of contact onsets C(t) (eq 4.13).
      elastic_energy: spring energy stored in current overlaps (with the central body too) [J].
      potential_energy: long-range potential energy 1/2 sum_ij phi_ij [J].
      external_energy: potential energy in the central body's field, -G M_c sum_i m_i/r_ic [J].
      overflow: True once a fixed-capacity structure of the force computation (HLC cells) ran
        out of room; the driver then grows it and redoes the block.
    """

    position: jax.Array
    velocity: jax.Array
    force: jax.Array
    radius: jax.Array
    mass: jax.Array
    charge: jax.Array
    time: jax.Array
    step: jax.Array
    collisions: jax.Array
    elastic_energy: jax.Array
    potential_energy: jax.Array
    external_energy: jax.Array
    overflow: jax.Array

    @classmethod
    def create(cls, position, velocity, radius, mass, charge=None):
        """State with zero force, time, step and collision count (forces are filled by the integrator).

        Concrete inputs are validated: finite positions and velocities, positive radii and masses.
        """
        require_finite("position", position)
        require_finite("velocity", velocity)
        require_in_range("radius", radius, 0.0, low_open=True)
        require_in_range("mass", mass, 0.0, low_open=True)
        position = jnp.asarray(position, dtype=float)
        n = position.shape[0]
        radius = jnp.broadcast_to(jnp.asarray(radius, dtype=float), (n,))
        mass = jnp.broadcast_to(jnp.asarray(mass, dtype=float), (n,))
        charge = mass if charge is None else jnp.broadcast_to(jnp.asarray(charge, dtype=float), (n,))
        return cls(
            position=position,
            velocity=jnp.asarray(velocity, dtype=float),
            force=jnp.zeros_like(position),
            radius=radius,
            mass=mass,
            charge=charge,
            time=jnp.zeros((), float),
            step=jnp.zeros((), jnp.int64),
            collisions=jnp.zeros((), jnp.int64),
            elastic_energy=jnp.zeros((), float),
            potential_energy=jnp.zeros((), float),
            external_energy=jnp.zeros((), float),
            overflow=jnp.zeros((), bool),
        )
