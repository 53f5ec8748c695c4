"""The long-range term of a run: the one interface every long-range method implements.

A run's force model (:class:`granjax.forces.model.ForceModel`) asks its long-range term three
things, and nothing else:

- ``term(positions [N, 3], charges [N], strength) -> (forces [N, 3] in [N], potential energy [J],
  overflow flag)`` for one ensemble member (jittable; the term is static, hashable
  configuration, the arrays and ``strength`` are traced);
- ``term.grown()``: the same method with more room, after a block whose flag was raised (the
  block is then redone, see :func:`granjax.simulation.simulate`);
- ``term.checkpoint_state()``: what a checkpoint must keep so that a resumed run continues bit
  for bit (its structure and grown capacity); the classmethod ``resumed(settings, state, ...)``
  builds the term back from it.

A term may also keep state between steps: ``term.pair_list(positions)`` (outside jit) gives
one member's pair list, or None for a term without one (the default); a run carries it beside
the contact list, passes it to ``term(positions, charges, strength, pair_list)`` after
``term.refreshed(pair_list, positions)`` (jittable: rebuilt when stale) and stores it in its
checkpoints. P3M and PME keep the Verlet list of their short-range pairs
(:class:`granjax.forces.screened.PairList`); its overflow flag is the term's.

A method is built from a scene's ``[long_range]`` section by the classmethod ``for_run``; the
registry :data:`granjax.registry.LONG_RANGE_METHODS` maps the section's ``method`` name to the
class. Adding a method is one new module with a :class:`LongRangeTerm` subclass and one line
in that registry.
"""

import abc
import dataclasses
import json
from dataclasses import dataclass
from typing import ClassVar

import jax.numpy as jnp


class LongRangeTerm(abc.ABC):
    """Abstract long-range term (see the module doc); subclasses are frozen dataclasses."""

    @abc.abstractmethod
    def __call__(self, positions, charges, strength):
        """(forces [N, 3] in [N], potential energy [J], overflow flag) of one member (eq 2.1)."""

    def pair_list(self, positions, rows=None):
        """One member's pair list at host ``positions`` [N, 3] (room for ``rows`` partners a
        particle, or the term's own choice), or None: this term keeps none."""
        return None

    def refreshed(self, pair_list, positions):
        """``pair_list`` made valid at ``positions`` (jit-able); only terms that keep one get one."""
        return pair_list

    @classmethod
    @abc.abstractmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        """The term a scene's ``[long_range]`` ``settings`` ask for, in a box of edges ``box`` [m].

        ``positions`` [M, N, 3] are the members' initial positions (to size cell capacities);
        ``charges`` [N] the charges c_i (the masses for gravity, eq 2.1); ``radius`` the
        particle radius a [m] (no cell may be narrower than a particle)."""

    @property
    def capacity(self):
        """Particle slots per cell, or None for a method without cells (it cannot overflow)."""
        return None

    def grown(self):
        """The same method with room for more (here: twice the capacity)."""
        return self

    def checkpoint_state(self):
        """Scalars and strings a checkpoint stores for :meth:`resumed` (none here)."""
        return {}

    def restored(self, state):
        """The term with the ``state`` a checkpoint stored (:meth:`checkpoint_state`)."""
        return self

    @classmethod
    def resumed(cls, settings, state, **run):
        """The term a checkpoint's ``state`` describes; by default the one :meth:`for_run`
        builds from ``run`` (box, periodic, positions, charges, radius), :meth:`restored`."""
        return cls.for_run(settings, **run).restored(state)


@dataclass(frozen=True)
class CellTerm(LongRangeTerm):
    """A term evaluated by a cell structure (HLC, P3M) whose per-cell slots may overflow.

    Attributes:
      structure: a frozen dataclass (of the subclass's ``structure_type``) with a ``capacity``
        field, whose call gives (forces, per-particle potentials [J], overflow flag).
    """

    structure: object
    structure_type: ClassVar[type]

    def __call__(self, positions, charges, strength):
        force, potentials, overflow = self.structure(positions, charges, strength)
        return force, 0.5 * jnp.sum(potentials), overflow

    @property
    def capacity(self):
        return self.structure.capacity

    def with_capacity(self, capacity):
        """The same term with ``capacity`` slots per cell."""
        return dataclasses.replace(self, structure=dataclasses.replace(self.structure, capacity=int(capacity)))

    def grown(self):
        return self.with_capacity(2 * self.capacity)

    def checkpoint_state(self):
        # the whole structure, not only its capacity: P3M's mesh was chosen on the first
        # positions, and a resumed run must keep it to continue bit for bit
        return {"long_range_structure": json.dumps(dataclasses.asdict(self.structure))}

    def restored(self, state):
        capacity = int(state.get("hlc_capacity", 0))  # checkpoints written before the whole structure was
        return self.with_capacity(capacity) if capacity else self

    @classmethod
    def resumed(cls, settings, state, **run):
        # straight from the stored structure: searching again (P3M's for_tolerance) would cost
        # seconds, and could fail on positions that no longer meet the tolerance
        if "long_range_structure" not in state:
            return super().resumed(settings, state, **run)
        fields = json.loads(state["long_range_structure"])
        return cls(cls.structure_type(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}))


@dataclass(frozen=True)
class ScreenedTerm(CellTerm):
    """A cell term whose short range is an erfc-screened pair sum (P3M, PME): when its
    structure has a skin, a run keeps the sum's :class:`~granjax.forces.screened.PairList`
    between steps, and a step reads each particle's listed partners instead of its 27 cells.

    Its ``structure`` has a ``pairs`` property (:class:`~granjax.forces.screened.ScreenedPairs`)
    and takes the list's partners as a fourth argument.
    """

    def __call__(self, positions, charges, strength, pair_list=None):
        if pair_list is None:
            return super().__call__(positions, charges, strength)
        force, potentials, _ = self.structure(positions, charges, strength, pair_list.neighbours)
        return force, 0.5 * jnp.sum(potentials), pair_list.overflow

    def pair_list(self, positions, rows=None):
        pairs = self.structure.pairs
        return pairs.pair_list(positions, rows) if pairs.skin > 0.0 else None

    def refreshed(self, pair_list, positions):
        return self.structure.pairs.refreshed(pair_list, positions)

    @classmethod
    def for_structure(cls, structure, settings, positions, periodic):
        """The term of ``structure`` with a skin of ``settings.skin`` r_c (less where a periodic
        box has no room for it) and 1.5x the fullest short-range cell of any member's
        ``positions`` [M, N, 3] as capacity."""
        skin = structure.pairs.largest_skin(structure.box, structure.cutoff, settings.skin, periodic)
        structure = dataclasses.replace(structure, skin=skin)
        return cls(structure).with_capacity(headroom_capacity([structure.pairs.occupancy(x) for x in positions]))


def headroom_capacity(occupancies, headroom=1.5):
    """Slots per cell for a run: ``headroom`` times the fullest cell of any member, at least 2."""
    return max(2, int(headroom * max(occupancies)) + 1)
