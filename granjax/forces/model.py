"""The total force on an ensemble: contacts, an optional long-range term, an optional central body.

:class:`ForceModel` is what the integrator calls each step. Its long-range term is any
:class:`granjax.forces.term.LongRangeTerm` (direct, PME, HLC, P3M); its contacts are the
spring-dashpot law of :mod:`granjax.contact`; its central body a
:class:`granjax.forces.central.CentralBody`. The physical parameters that may be vmapped over
members or differentiated are :class:`Parameters` (array leaves); everything else is static.
"""

import dataclasses as dataclasses_std
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp

from granjax._jax_md import dataclasses
from granjax.contact.spring_dashpot import SpringDashpot, contact_forces
from granjax.forces.term import LongRangeTerm
from granjax.runtime.sharding import member_by_member


@dataclasses.dataclass
class Parameters:
    """Physical parameters a run can be vmapped (leading axis = member) or differentiated over.

    Attributes:
      contact: the :class:`SpringDashpot` law (restitution, contact duration).
      strength: k of eq 2.1 [m^3 kg^-1 s^-2 for c = m]; k > 0 attracts, 0 switches it off.
    """

    contact: SpringDashpot
    strength: jax.Array


class ForceResult(NamedTuple):
    """Forces on an ensemble [M, N, 3] in [N], per-member onsets and energies [M] in [J], the
    long-range overflow flags [M] and the contact list (with the long-range pair lists) as this
    evaluation leaves it."""

    force: jax.Array
    onsets: jax.Array
    elastic_energy: jax.Array
    potential_energy: jax.Array
    external_energy: jax.Array
    overflow: jax.Array
    contacts: object


@dataclass(frozen=True)
class ForceModel:
    """Total force on an ensemble: contacts, an optional long-range term and an optional central body.

    ``ForceModel(boundary, long_range, central)(states, contacts, params, dt) -> ForceResult``
    takes the whole ensemble (member axis first): the contacts of all members are one gather and
    one scatter (:func:`granjax.contact.contact_forces`), the long-range and central terms are
    mapped over the members. ``central`` is a :class:`granjax.forces.central.CentralBody` (its
    contacts use the same law). ``long_range_every = K > 1`` leaves the long-range term out of
    the per-step force: the integrator applies it as an impulse every K steps
    (:meth:`multiple_time_step`).
    """

    boundary: object
    long_range: LongRangeTerm | None = None
    central: object = None
    long_range_every: int = 1

    def __post_init__(self):
        if not isinstance(self.long_range_every, int) or self.long_range_every < 1:
            raise ValueError(f"long_range_every = {self.long_range_every!r} must be an integer >= 1 "
                             "(steps between long-range kicks)")

    @property
    def multiple_time_step(self):
        """K: steps per outer (long-range) step; 1 when the long-range force acts every step."""
        return 1 if self.long_range is None else self.long_range_every

    def long_range_term(self, state, params, carried=None):
        """(long-range forces [N, 3], potential energy [J], overflow flag, carried state) of one
        member: the term's call (:class:`~granjax.forces.term.LongRangeTerm`)."""
        return self.long_range(state.position, state.charge, params.strength, carried)

    def long_range_states(self, positions, previous=None):
        """The long-range term's states of an ensemble at host ``positions`` [M, N, 3] (with
        more room than ``previous``, states that overflowed), or None."""
        return None if self.long_range is None else self.long_range.initial_state(positions, previous)

    def __call__(self, states, contacts, params, time_step):
        contact = contact_forces(
            params.contact, self.boundary.displacement_fn(), states.position, states.velocity, states.mass,
            states.radius, contacts, time_step,
        )
        force, elastic = contact.force, contact.elastic_energy
        zero = jnp.zeros_like(elastic)
        potential, external, overflow = zero, zero, jnp.zeros(zero.shape, bool)
        lists = contacts.long_range
        if self.multiple_time_step == 1 and self.long_range is not None:
            long_range, potential, overflow, lists = member_by_member(self.long_range_term, states, params, lists)
            force = force + long_range
        if self.central is not None:
            body = jax.vmap(lambda s, p: self.central(p.contact, s.position, s.velocity, s.mass, s.radius, time_step))(
                states, params)
            force, external, elastic = force + body.force, body.potential_energy, elastic + body.elastic_energy
        # the overflow flag accumulates: one step without room spoils the block it is in
        contacts = contacts.set(touching=contact.touching, near=contact.near, near_touching=contact.near_touching,
                                reach_left=contact.reach_left,
                                near_overflow=contacts.near_overflow | contact.near_overflow, long_range=lists)
        return ForceResult(force, contact.onsets, elastic, potential, external, overflow, contacts)

    def grown(self):
        """The same model with a long-range term that has more room (after an overflow)."""
        return self if self.long_range is None else dataclasses_std.replace(self, long_range=self.long_range.grown())

    def checkpoint_state(self):
        """What a checkpoint stores of the long-range term (its ``resumed`` takes it back)."""
        return {} if self.long_range is None else self.long_range.checkpoint_state()
