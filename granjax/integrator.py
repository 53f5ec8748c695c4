"""Velocity Verlet for velocity-dependent (dashpot) forces, stepping a whole ensemble at once.

The thesis integrates with position Verlet and central-difference velocities (eqs 3.2-3.3). A
dashpot needs the velocity at the time the force acts, which velocity Verlet provides to second
order: after the half kick and drift, the dashpot sees ``v(t+dt) ~ v(t+dt/2) + a(t) dt/2`` and
the second half kick uses the new force. With the onset-weighted dashpot of
:meth:`granjax.contact.SpringDashpot.normal_force` the restitution error is O(dt^2).

A step is ``drift -> (shared) neighbour check -> force and kick``; the first and last parts are
vmapped over ensemble members, the neighbour-list rebuild decision is taken once for all.
"""

from dataclasses import dataclass
from typing import Callable

import jax
import jax.numpy as jnp

from granjax.boundary import Boundary
from granjax.neighbors import ContactSearch


@dataclass(frozen=True)
class VelocityVerlet:
    """Static integrator description.

    Attributes:
      boundary: the :class:`Boundary`.
      search: the :class:`ContactSearch` providing candidate pairs.
      force_fn: ``force_fn(state, neighbors, params, step_displacement, time_step) -> ForceResult``
        for one member (see :class:`granjax.simulation.ForceModel`).
      time_step: dt [s].
    """

    boundary: Boundary
    search: ContactSearch
    force_fn: Callable
    time_step: float

    def _drift(self, state):
        dt = self.time_step
        half_velocity = state.velocity + 0.5 * dt * state.force / state.mass[:, None]
        position, half_velocity = self.boundary.drift(state.position, half_velocity, state.radius, half_velocity * dt)
        moved = jax.vmap(self.boundary.displacement_fn())(position, state.position)
        return state.set(position=position, velocity=half_velocity), moved

    def _kick(self, state, moved, neighbors, params):
        dt = self.time_step
        predicted = state.velocity + 0.5 * dt * state.force / state.mass[:, None]
        result = self.force_fn(state.set(velocity=predicted), neighbors, params, moved, dt)
        return state.set(
            velocity=state.velocity + 0.5 * dt * result.force / state.mass[:, None],
            force=result.force,
            time=state.time + dt,
            step=state.step + 1,
            collisions=state.collisions + result.onsets,
            elastic_energy=result.elastic_energy,
            potential_energy=result.potential_energy,
            external_energy=result.external_energy,
            overflow=state.overflow | result.overflow,
        )

    def initialize(self, states, neighbors, params):
        """Fill ``force`` of an ensemble of states (leading axis = member) at their positions."""

        def one(state, nbrs, p):
            result = self.force_fn(state, nbrs, p, jnp.zeros_like(state.position), self.time_step)
            return state.set(force=result.force, elastic_energy=result.elastic_energy,
                             potential_energy=result.potential_energy, external_energy=result.external_energy,
                             overflow=state.overflow | result.overflow)

        return jax.vmap(one)(states, neighbors, params)

    def step(self, states, neighbors, params):
        """Advance every member by one time step; returns (states, neighbors)."""
        states, moved = jax.vmap(self._drift)(states)
        stale = jnp.any(jax.vmap(self.search.needs_rebuild)(states.position, neighbors))
        neighbors = jax.lax.cond(stale, jax.vmap(self.search.rebuild), lambda _, n: n, states.position, neighbors)
        return jax.vmap(self._kick)(states, moved, neighbors, params), neighbors
