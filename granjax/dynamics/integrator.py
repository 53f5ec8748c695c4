"""Velocity Verlet for velocity-dependent (dashpot) forces, stepping a whole ensemble at once.

The thesis integrates with position Verlet and central-difference velocities (eqs 3.2-3.3). A
dashpot needs the velocity at the time the force acts, which velocity Verlet provides to second
order: after the half kick and drift, the dashpot sees ``v(t+dt) ~ v(t+dt/2) + a(t) dt/2`` and
the second half kick uses the new force. With the onset-weighted dashpot of
:meth:`granjax.contact.SpringDashpot.normal_force` the restitution error is O(dt^2).

A step is ``drift -> (shared) neighbour check -> force and kick``; drift and kick are vmapped
over ensemble members, the neighbour-list rebuild decision is taken once for all, and the
force model takes the whole ensemble (its contacts are one gather and one scatter).

Multiple time stepping (impulse r-RESPA; Tuckerman, Berne and Martyna, J. Chem. Phys. 97, 1990
(1992)): a long-range force that changes slowly next to the contacts can act as a kick of
K dt / 2 at both ends of an outer step of K inner steps, which costs one long-range evaluation
per K steps and stays symplectic and time reversible. The closing half kick of one outer step
and the opening half of the next use the same force, at the same positions; the opening half
rides in ``state.force`` (fast force + K x long-range force) into the next half kick, so the
velocities stored at every K-th step are the synchronous ones. The dashpot's velocity
prediction in the first inner step after an outer kick then includes that opening half kick, an
O(K dt F_long / m) error in the damping of that one step.
"""

from dataclasses import dataclass
from typing import Callable

import jax
import jax.numpy as jnp

from granjax.boundary import Boundary
from granjax.contact.neighbors import ContactSearch
from granjax.runtime import compiler
from granjax.runtime.sharding import member_by_member


@dataclass(frozen=True)
class VelocityVerlet:
    """Static integrator description.

    Attributes:
      boundary: the :class:`Boundary`.
      search: the :class:`ContactSearch` providing candidate pairs.
      force_fn: a :class:`granjax.forces.model.ForceModel`: ``force_fn(states, contacts, params,
        time_step) -> ForceResult`` for the ensemble, with its
        ``multiple_time_step`` K and ``long_range_term`` (one member) for the outer kicks when K > 1.
      time_step: dt [s] (the inner step; the outer one is K dt).
    """

    boundary: Boundary
    search: ContactSearch
    force_fn: Callable
    time_step: float

    def _drift(self, state):
        dt = self.time_step
        half_velocity = state.velocity + 0.5 * dt * state.force / state.mass[:, None]
        position, half_velocity = self.boundary.drift(state.position, half_velocity, state.radius, half_velocity * dt)
        return state.set(position=position, velocity=half_velocity)

    def _kick(self, state, contacts, params):
        """Second half kick of the whole ensemble with the forces at the drifted positions;
        returns (states, contacts)."""
        dt = self.time_step
        predicted = state.velocity + 0.5 * dt * state.force / state.mass[..., None]
        result = self.force_fn(state.set(velocity=predicted), contacts, params, dt)
        return state.set(
            velocity=state.velocity + 0.5 * dt * result.force / state.mass[..., None],
            force=result.force,
            time=state.time + dt,
            step=state.step + 1,
            collisions=state.collisions + result.onsets,
            elastic_energy=result.elastic_energy,
            # between outer kicks the long-range energy is the one of the last outer step
            potential_energy=result.potential_energy if self.force_fn.multiple_time_step == 1 else state.potential_energy,
            external_energy=result.external_energy,
            overflow=state.overflow | result.overflow,
        ), result.contacts

    def allocate(self, states):
        """What the integrator carries for an ensemble at its positions (outside jit): the
        contact lists (:meth:`ContactSearch.allocate_ensemble`) and, for a long-range term that
        keeps one, its pair lists (:meth:`ForceModel.long_range_states`)."""
        contacts = self.search.allocate_ensemble(states.position, states.radius)
        return contacts.set(long_range=self.force_fn.long_range_states(states.position))

    def initialize(self, states, contacts, params):
        """Fill ``force`` of an ensemble of states (leading axis = member) at their positions."""
        # room for every candidate: this one evaluation cannot overflow, so no caller has to check it
        capacity = contacts.touching.shape[-1]
        roomy = contacts.set(near=jnp.full(contacts.touching.shape, capacity, jnp.int32),
                             near_touching=jnp.zeros(contacts.touching.shape, bool),
                             reach_left=jnp.full_like(contacts.reach_left, -1.0),
                             near_overflow=jnp.zeros_like(contacts.near_overflow))
        result = _forces_of(self, states, roomy, params)
        states = states.set(force=result.force, elastic_energy=result.elastic_energy,
                            potential_energy=result.potential_energy, external_energy=result.external_energy,
                            overflow=states.overflow | result.overflow)
        if self.force_fn.multiple_time_step > 1:
            states, _ = member_by_member(lambda s, p, l: self._outer_kick(s, p, l, closing=False), states, params,
                                         contacts.long_range)
        return states

    def _outer_kick(self, state, params, carried, closing=True):
        """Long-range impulse at an outer-step boundary: the closing half kick K dt / 2 (if
        ``closing``) and the opening half of the next outer step, carried in ``force``; returns
        (state, the state the term carries, refreshed)."""
        every = self.force_fn.multiple_time_step
        force, potential, overflow, carried = self.force_fn.long_range_term(state, params, carried)
        velocity = state.velocity + 0.5 * every * self.time_step * force / state.mass[:, None] if closing else state.velocity
        return state.set(velocity=velocity, force=state.force + every * force, potential_energy=potential,
                         overflow=state.overflow | overflow), carried

    def step(self, states, contacts, params):
        """Advance every member by one time step; returns (states, contacts)."""
        previous = states.position
        with jax.named_scope("drift"):
            states = jax.vmap(self._drift)(states)
        with jax.named_scope("rebuild_check"):
            stale = jnp.any(jax.vmap(self.search.needs_rebuild)(states.position, contacts.candidates))
        with jax.named_scope("rebuild"):
            contacts = jax.lax.cond(stale, lambda c: self.search.refresh(c, states.position, previous, states.radius),
                                    lambda c: c, contacts)
        with jax.named_scope("kick"):
            states, contacts = self._kick(states, contacts, params)
        every = self.force_fn.multiple_time_step
        if every > 1:
            # decided once for the ensemble (members step in lockstep): inside vmap a cond
            # would evaluate the long-range force every step
            states, lists = jax.lax.cond(states.step[0] % every == 0,
                                         lambda s, p, l: member_by_member(self._outer_kick, s, p, l),
                                         lambda s, _, l: (s, l), states, params, contacts.long_range)
            contacts = contacts.set(long_range=lists)
        return states, contacts


def _forces_of(integrator, states, contacts, params):
    """The force model's evaluation at the states' positions, compiled once per integrator and
    shapes (op by op, a first evaluation at N = 1e4 lowered ~90 small computations one at a time)."""
    return integrator.force_fn(states, contacts, params, integrator.time_step)


_forces_of = compiler.jit(_forces_of, static_argnums=0)
