"""The long-range term of a run: the one interface every long-range method implements.

A run's force model (:class:`granjax.forces.model.ForceModel`) asks its long-range term these
things, and nothing else:

- ``term(positions [N, 3], charges [N], strength, state) -> (forces [N, 3] in [N], potential
  energy [J], overflow flag, state)`` for one ensemble member (jittable; the term is static,
  hashable configuration, the arrays, ``strength`` and ``state`` are traced). ``state`` is
  what the term carries from step to step (a pytree, or None for a term that keeps nothing);
  the run stores it in its checkpoints;
- ``term.initial_state(positions [M, N, 3])`` (outside jit): the members' states stacked, or
  None (the default);
- ``term.grown()``: the same method with more room, after a block whose flag was raised (the
  block is then redone, see :func:`granjax.dynamics.simulation.simulate`), and
  ``term.initial_state(positions, previous)`` states with more room than the ``previous``
  ones that overflowed;
- ``term.checkpoint_state()``: what a checkpoint must keep so that a resumed run continues bit
  for bit (its structure and grown capacity); the classmethod ``resumed(settings, state, ...)``
  builds the term back from it.

A method is built from its settings by the classmethod ``for_run(settings, ...)``; ``settings``
is an instance of the class's ``Settings`` (a frozen dataclass: the scene keys the method
reads, validated by itself, see :mod:`granjax.registry`). P3M and PME carry the Verlet list of
their short-range pairs (:class:`granjax.forces.screened.PairList`) as their state; its
overflow flag is the term's. A new method, inside granjax or outside it, is a subclass
registered with :func:`granjax.registry.register_long_range`.
"""

import abc
import dataclasses
import json
from dataclasses import dataclass
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from granjax.registry import NoSettings


class LongRangeTerm(abc.ABC):
    """Abstract long-range term (see the module doc); subclasses are frozen dataclasses."""

    Settings: ClassVar[type] = NoSettings

    @abc.abstractmethod
    def __call__(self, positions, charges, strength, state=None):
        """(forces [N, 3] in [N], potential energy [J], overflow flag, state) of one member (eq 2.1)."""

    def initial_state(self, positions, previous=None):
        """The members' stacked states at host ``positions`` [M, N, 3] (with more room than
        ``previous``, states that overflowed), or None: this term keeps none."""
        return None

    @classmethod
    @abc.abstractmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        """The term its ``settings`` (a ``cls.Settings``) ask for, in a box of edges ``box`` [m].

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

    @classmethod
    def resumed(cls, settings, state, **run):
        """The term a checkpoint's ``state`` describes; by default the one :meth:`for_run`
        builds from ``run`` (box, periodic, positions, charges, radius)."""
        return cls.for_run(settings, **run)


@dataclass(frozen=True)
class CellTerm(LongRangeTerm):
    """A term evaluated by a cell structure (HLC, P3M) whose per-cell slots may overflow.

    Attributes:
      structure: a frozen dataclass (of the subclass's ``structure_type``) with a ``capacity``
        field, whose call gives (forces, per-particle potentials [J], overflow flag).
    """

    structure: object
    structure_type: ClassVar[type]

    def __call__(self, positions, charges, strength, state=None):
        force, potentials, overflow = self.structure(positions, charges, strength)
        return force, 0.5 * jnp.sum(potentials), overflow, state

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
    and takes the list's partners as a fourth argument; the list is the term's state.
    """

    def __call__(self, positions, charges, strength, state=None):
        if state is None:
            return super().__call__(positions, charges, strength)
        with jax.named_scope("pair_list"):
            state = self.structure.pairs.refreshed(state, positions)
        force, potentials, _ = self.structure(positions, charges, strength, state.neighbours)
        return force, 0.5 * jnp.sum(potentials), state.overflow, state

    def initial_state(self, positions, previous=None):
        """The members' pair lists with one room for all, or None without a skin. ``previous``
        (lists that overflowed) sets a floor: room for 1.25x the most partners they ever held,
        plus one, so that a regrown list does not overflow again at once."""
        pairs = self.structure.pairs
        if pairs.skin <= 0.0:
            return None
        lists = [pairs.pair_list(x) for x in positions]
        rows = max(int(x.neighbours.shape[-1]) for x in lists)
        if previous is not None:
            rows = max(rows, int(1.25 * int(np.max(np.asarray(previous.fullest)))) + 1)
        lists = [x if x.neighbours.shape[-1] == rows else pairs.pair_list(p, rows) for x, p in zip(lists, positions)]
        return jax.tree_util.tree_map(lambda *leaves: jnp.stack(leaves), *lists)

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
