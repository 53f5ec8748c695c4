"""Contact candidates from a cell list, with a skin and overflow detection.

The candidate list holds every pair closer than ``cutoff + skin``, each once
(:mod:`granjax.contact.cell_list`). It is rebuilt inside jit when some particle has moved more
than ``skin/2`` since the last build; the decision is taken once for a whole ensemble, so a
vmapped run does not rebuild every member at every step (``lax.cond`` under ``vmap`` would). A
rebuild that finds more pairs than the fixed capacity sets the overflow flag;
:mod:`granjax.dynamics.simulation` then reallocates outside jit and redoes the block, so no
contact is ever lost.

A :class:`ContactList` is what the integrator carries: the candidates, which of them touched at
the last force evaluation (an onset is a pair that touches now and did not then) and room for
the few candidates within reach of contact at a step (:func:`granjax.contact.contact_forces`
evaluates the law on those only; more than the room sets the overflow flag too).
"""

import math
from dataclasses import dataclass
from functools import cached_property

import jax
import jax.numpy as jnp
import numpy as np

from granjax._jax_md import dataclasses
from granjax.boundary import Boundary, squared_length
from granjax.contact import cell_list
from granjax.runtime import compiler
from granjax.runtime.memory import contact_pairs_per_particle, require_memory, run_bytes

# Room for the near candidates, as a fraction of the candidate capacity: in the demo gas
# (nu = 0.076, skin d/2) 2.4-3.2 % of the candidates are within NEAR_STEPS steps of contact
# (N = 1e3-1e4, measured); clustering grows the room on overflow.
NEAR_FRACTION = 1 / 16
NEAR_MINIMUM = 8


@dataclasses.dataclass
class ContactList:
    """What the integrator carries for the contacts of an ensemble (member axis first).

    Attributes:
      candidates: the pairs within cutoff + skin, a :class:`~granjax.contact.cell_list.CandidateList`
        (``idx`` [M, 2, P]).
      touching: [M, P] True where a candidate pair overlapped at the last pass over all
        candidates, or at the last force evaluation for the pairs outside ``near``.
      near: [M, C] the candidates within reach of contact at the last pass over all of them (P
        pads); its length C is the room the contact law is evaluated in.
      near_touching: [M, C] True where a near pair overlapped at the last force evaluation.
      reach_left: [M] how much closer spheres outside ``near`` may come before the next pass
        over all candidates [m]; negative asks for one at the next evaluation.
      near_overflow: [M] True once more than C candidates were within reach at a pass.
      long_range: the long-range term's pair lists [M, ...] (a
        :class:`granjax.forces.screened.PairList`), or None for a term that keeps none; they
        ride here because they are neighbour lists too, carried and checkpointed with these.
    """

    candidates: object
    touching: jax.Array
    near: jax.Array
    near_touching: jax.Array
    reach_left: jax.Array
    near_overflow: jax.Array
    long_range: object = None

    @property
    def idx(self):
        return self.candidates.idx

    @property
    def reference_position(self):
        return self.candidates.reference_position

    @property
    def did_buffer_overflow(self):
        return self.candidates.did_buffer_overflow | self.near_overflow


@dataclass(frozen=True)
class ContactSearch:
    """Static description of the contact search.

    Attributes:
      boundary: the :class:`Boundary` (its metric and box size the cell grid).
      cutoff: largest contact distance, 2 max(a_i) [m].
      skin: extra shell [m]; the list is rebuilt after a displacement of skin/2.
      capacity_multiplier: head-room allocated above the pair count found (jax-md's meaning).
      brute_force: use all N(N-1)/2 pairs, no cell list (reference for tests, small N).
    """

    boundary: Boundary
    cutoff: float
    skin: float
    capacity_multiplier: float = 1.5
    brute_force: bool = False

    @cached_property
    def grid(self):
        """The :class:`~granjax.contact.cell_list.CellGrid` of cells cutoff + skin wide."""
        return cell_list.CellGrid.of(self.boundary.box, self.cutoff + self.skin, self.boundary.kind == "periodic")

    def allocate(self, position, extra_capacity=0):
        """New candidate list for ``position`` [N, 3] (outside jit); ``extra_capacity`` pairs per particle."""
        return jax.tree_util.tree_map(lambda x: x[0], self.allocate_ensemble(position[None], None, extra_capacity).candidates)

    def allocate_ensemble(self, positions, radius, extra_capacity=0, near_capacity=None, at_least=None):
        """:class:`ContactList` of an ensemble at ``positions`` [M, N, 3] with radii [M, N] in [m]
        (None: no touching flags are needed): one candidate list per member, all with the
        capacity the fullest member needs times ``capacity_multiplier`` (plus ``extra_capacity``
        pairs per particle; no less than the candidates ``at_least`` hold, if given), the pairs
        touching at ``positions`` and room for ``near_capacity`` pairs within reach of contact
        (default: a fraction of the candidate capacity)."""
        positions = jnp.asarray(positions)
        members, n = positions.shape[:2]
        radius = jnp.zeros(positions.shape[:2]) if radius is None else jnp.asarray(radius)
        if self.brute_force:
            first = _AllPairs.build(n, positions[0])
            candidates, flags = _members_candidates(self, positions, radius, _broadcast(first, members))
        else:
            candidates, flags = self._sized_candidates(positions, radius, extra_capacity, at_least)
        capacity = candidates.idx.shape[-1]
        room = near_capacity or max(NEAR_MINIMUM, math.ceil(NEAR_FRACTION * capacity))
        return ContactList(
            candidates=candidates,
            touching=flags,
            near=jnp.full((members, room), capacity, jnp.int32),
            near_touching=jnp.zeros((members, room), bool),
            # the dtype a step gives it: a weakly typed start would compile every block twice
            reach_left=jnp.full(members, -1.0, positions.dtype),
            near_overflow=jnp.zeros(members, bool),
        )

    def _sized_candidates(self, positions, radius, extra_capacity, at_least=None):
        """Candidate lists of every member and their touching flags, with room for what the
        fullest member holds times the multiplier (plus ``extra_capacity`` pairs a particle),
        and no fewer pairs and cell slots than the candidates ``at_least``: one build with a
        generous guess counts them, and the list is cut to size."""
        members, n = positions.shape[:2]
        volume_fraction = n * math.pi / 6.0 * self.cutoff**3 / math.prod(self.boundary.box)
        reach = 1.0 + self.skin / self.cutoff
        pairs = contact_pairs_per_particle(volume_fraction, reach, self.capacity_multiplier)
        require_memory(f"a contact list for N = {n} (cut-off + skin = {self.cutoff + self.skin:.3g} m)",
                       run_bytes(n, members, pairs + extra_capacity), "lower the number of particles or the skin")
        # a particle examines the particles of its own cell and of the stencil's, per_cell each on average
        per_cell = n * math.prod(self.grid.width) / math.prod(self.boundary.box)
        capacity = math.ceil(2.0 * n * pairs) + extra_capacity * n + 16
        slots = math.ceil(2.0 * n * per_cell * len(self.grid.offsets) * self.capacity_multiplier) + 16
        while True:
            candidates, flags, (examined, found) = _members_built(self, positions, radius, capacity, slots)
            examined, found = int(np.max(examined)), int(np.max(found))
            needed = math.ceil(found * self.capacity_multiplier) + extra_capacity * n + 1
            needed_slots = math.ceil(examined * self.capacity_multiplier) + extra_capacity * n * len(self.grid.offsets) + 1
            if at_least is not None:
                needed, needed_slots = max(needed, at_least.idx.shape[-1]), max(needed_slots, at_least.slots)
            if examined <= slots and needed <= capacity:
                break
            capacity, slots = max(capacity, 2 * needed), max(slots, 2 * needed_slots)
        candidates = candidates.set(idx=candidates.idx[..., :needed])
        return dataclasses.replace(candidates, slots=max(needed_slots, 1)), flags[:, :needed]

    def refresh(self, contacts, position, previous_position, radius):
        """``contacts`` with candidates rebuilt at ``position`` [M, N, 3] and their touching flags
        evaluated at ``previous_position``, where the last force evaluation was (jit-able); the
        near pairs, indices into the old list, are dropped and the next evaluation passes over
        all candidates."""
        from granjax.contact.spring_dashpot import touching

        candidates = jax.vmap(self.rebuild)(position, contacts.candidates)
        flags = touching(self.boundary.displacement_fn(), previous_position, radius, candidates.idx)
        return contacts.set(candidates=candidates, touching=flags, near=jnp.full_like(contacts.near, flags.shape[-1]),
                            reach_left=jnp.full_like(contacts.reach_left, -1.0))

    def rebuild(self, position, neighbors):
        """Rebuild ``neighbors`` at ``position`` with the same capacity (jit-able); its overflow
        flag stays set once raised, until the driver grows the list."""
        if self.brute_force:
            return neighbors.set(reference_position=position)
        rebuilt, _ = cell_list.build(position, self.grid, self.cutoff + self.skin, self.boundary.displacement_fn(),
                                     neighbors.idx.shape[-1], neighbors.slots)
        return rebuilt.set(overflow=rebuilt.overflow | neighbors.overflow)

    def needs_rebuild(self, position, neighbors):
        """True if some particle moved more than skin/2 since ``neighbors`` was built."""
        moved = jax.vmap(self.boundary.displacement_fn())(position, neighbors.reference_position)
        return jnp.any(squared_length(moved) > (0.5 * self.skin) ** 2)

    @staticmethod
    def pairs(neighbors):
        """[2, P] candidate pairs; entries equal to N pad."""
        return neighbors.idx

    @staticmethod
    def overflowed(neighbors):
        """True if any list (of an ensemble too) ran out of capacity."""
        return bool(np.any(np.asarray(neighbors.did_buffer_overflow)))

    @staticmethod
    def capacity(neighbors):
        """Candidate pairs a list has room for."""
        return int(neighbors.idx.shape[-1])

    @staticmethod
    def near_capacity(contacts):
        """Candidates within reach of contact a :class:`ContactList` has room for."""
        return int(contacts.near.shape[-1])

    def grown(self, contacts, positions, radius):
        """A :class:`ContactList` at ``positions`` with more room where ``contacts`` overflowed:
        1.5x the candidate capacity, twice the near-contact room (outside jit). No room ever
        shrinks: a list sized afresh to the current positions could be smaller than the one
        that overflowed, overflow again later and compile the run's step for every new size."""
        extra = 0
        if self.overflowed(contacts.candidates):
            extra = max(1, int(np.ceil(0.5 * self.capacity(contacts) / positions.shape[1])))
        near = self.near_capacity(contacts) * (2 if bool(np.any(np.asarray(contacts.near_overflow))) else 1)
        floor = None if self.brute_force else contacts.candidates
        while True:
            grown = self.allocate_ensemble(positions, radius, extra_capacity=extra, near_capacity=near, at_least=floor)
            if not self.overflowed(grown.candidates) and (extra == 0 or self.capacity(grown) > self.capacity(contacts)):
                return grown
            extra = 2 * max(extra, 1)


def _members_candidates(search, positions, radius, lists):
    """Every member's candidate list ``lists`` rebuilt at ``positions`` [M, N, 3], and which
    candidates touch there (compiled once per search and shapes: done op by op, the ensemble's
    set-up lowered ~200 small computations one at a time)."""
    from granjax.contact.spring_dashpot import touching

    candidates = jax.vmap(search.rebuild)(positions, lists)
    return candidates, touching(search.boundary.displacement_fn(), positions, radius, candidates.idx)


_members_candidates = compiler.jit(_members_candidates, static_argnums=0)


def _members_built(search, positions, radius, capacity, slots):
    """Every member's candidate list built afresh at ``positions`` [M, N, 3] with ``capacity``
    pairs and ``slots`` candidates, which candidates touch, and per member (candidates
    examined, pairs found)."""
    from granjax.contact.spring_dashpot import touching

    reach, displacement = search.cutoff + search.skin, search.boundary.displacement_fn()
    candidates, counts = jax.vmap(lambda p: cell_list.build(p, search.grid, reach, displacement, capacity, slots))(positions)
    return candidates, touching(displacement, positions, radius, candidates.idx), counts


_members_built = compiler.jit(_members_built, static_argnums=(0, 3, 4))


def _broadcast(tree, members):
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (members,) + jnp.shape(x)), tree)


@jax.tree_util.register_pytree_node_class
class _AllPairs:
    """Every unordered pair, the exact reference candidate set (same interface as a NeighborList)."""

    def __init__(self, idx, reference_position):
        self.idx = idx
        self.reference_position = reference_position

    @classmethod
    def build(cls, n, position):
        i, j = np.triu_indices(n, k=1)
        return cls(jnp.asarray(np.stack([i, j]), dtype=jnp.int32), jnp.asarray(position))

    def set(self, reference_position):
        return _AllPairs(self.idx, reference_position)

    @property
    def did_buffer_overflow(self):
        return jnp.zeros(jnp.shape(self.reference_position)[:-2], bool)

    def tree_flatten(self):
        return (self.idx, self.reference_position), None

    @classmethod
    def tree_unflatten(cls, _, children):
        return cls(*children)
