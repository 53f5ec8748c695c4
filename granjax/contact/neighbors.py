"""Contact candidates from jax-md cell/neighbour lists, with a skin and overflow detection.

The candidate list holds every pair closer than ``cutoff + skin`` (OrderedSparse: each pair
once). It is rebuilt inside jit when some particle has moved more than ``skin/2`` since the
last build; the decision is taken once for a whole ensemble, so a vmapped run does not rebuild
every member at every step (``lax.cond`` under ``vmap`` would). A rebuild that finds more
pairs than the fixed capacity sets jax-md's overflow flag; :mod:`granjax.dynamics.simulation` then
reallocates outside jit and redoes the block, so no contact is ever lost.

A :class:`ContactList` is what the integrator carries: the candidates, which of them touched at
the last force evaluation (an onset is a pair that touches now and did not then) and room for
the few candidates within reach of contact at a step (:func:`granjax.contact.contact_forces`
evaluates the law on those only; more than the room sets the overflow flag too).
"""

import math
import warnings
from dataclasses import dataclass
from functools import cached_property

import jax
import jax.numpy as jnp
import numpy as np

from granjax._jax_md import dataclasses, partition
from granjax.boundary import Boundary, squared_length
from granjax.runtime import compiler
from granjax.runtime.memory import contact_pairs_per_particle, require_memory, run_bytes

SLOW_ALL_PAIRS = 1000  # N from which an all-pairs rebuild costs more than ~0.1 s on a 2-core CPU
# Room for candidates within reach of contact, as a fraction of the candidate capacity: in the
# thesis's gases ~0.5 % of the candidates touch at a time (t_c times the collision rate, over
# the ~2 neighbours a skin of half a diameter holds); clustering grows the room on overflow.
NEAR_FRACTION = 1 / 32
NEAR_MINIMUM = 8


@dataclasses.dataclass
class ContactList:
    """What the integrator carries for the contacts of an ensemble (member axis first).

    Attributes:
      candidates: jax-md's neighbour list of pairs within cutoff + skin (``idx`` [M, 2, P]).
      touching: [M, P] True where a candidate pair overlapped at the last force evaluation.
      near: [M, C] the candidates within reach of contact at the last evaluation (P pads); its
        length C is the room the contact law is evaluated in.
      near_overflow: [M] True once more than C candidates were within reach at a step.
      long_range: the long-range term's pair lists [M, ...] (a
        :class:`granjax.forces.screened.PairList`), or None for a term that keeps none; they
        ride here because they are neighbour lists too, carried and checkpointed with these.
    """

    candidates: object
    touching: jax.Array
    near: jax.Array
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
    def _fns(self):
        # evaluated eagerly even when first asked for inside a trace (a step's rebuild under
        # lax.cond): jax-md converts the box when the functions are made, and a traced box kept
        # here leaked into the next allocate outside jit (UnexpectedTracerError after a resume)
        with jax.ensure_compile_time_eval():
            return partition.neighbor_list(
                self.boundary.displacement_fn(),
                np.asarray(self.boundary.box),
                r_cutoff=self.cutoff + self.skin,
                dr_threshold=0.0,  # always rebuild when asked: the skin test is ours (see module doc)
                capacity_multiplier=self.capacity_multiplier,
                disable_cell_list=self.brute_force,
                format=partition.OrderedSparse,
            )

    def allocate(self, position, extra_capacity=0):
        """New list for ``position`` [N, 3] (outside jit); ``extra_capacity`` pairs per particle."""
        if self.brute_force:
            return _AllPairs.build(position.shape[0], position)
        n = position.shape[0]
        volume_fraction = n * math.pi / 6.0 * self.cutoff**3 / math.prod(self.boundary.box)
        pairs = contact_pairs_per_particle(volume_fraction, 1.0 + self.skin / self.cutoff, self.capacity_multiplier)
        require_memory(f"a contact list for N = {n} (cut-off + skin = {self.cutoff + self.skin:.3g} m)",
                       run_bytes(n, 1, pairs + extra_capacity), "lower the number of particles or the skin")
        if n >= SLOW_ALL_PAIRS and np.any(np.asarray(self.boundary.box) < 3.0 * (self.cutoff + self.skin)):
            # jax-md then silently builds every list from all N^2 pairs
            warnings.warn(
                f"box {tuple(self.boundary.box)} holds fewer than 3 contact cells of cutoff + skin = "
                f"{self.cutoff + self.skin:.3g} m along some axis: jax-md falls back to all N^2 pairs, "
                f"slow to rebuild for N = {n}; make that side at least 3 (cutoff + skin)", stacklevel=2)
        return self._fns.allocate(position, extra_capacity=extra_capacity)

    def allocate_ensemble(self, positions, radius, extra_capacity=0, near_capacity=None):
        """:class:`ContactList` of an ensemble at ``positions`` [M, N, 3] with radii [M, N] in [m]:
        one candidate list per member, all with the largest capacity needed (plus
        ``extra_capacity`` pairs per particle), the pairs touching at ``positions`` and room
        for ``near_capacity`` pairs within reach of contact (default: a fraction of the
        candidate capacity)."""
        first = self.allocate(positions[0], extra_capacity)
        candidates, flags = _members_candidates(self, jnp.asarray(positions), jnp.asarray(radius), first)
        capacity = candidates.idx.shape[-1]
        room = near_capacity or max(NEAR_MINIMUM, math.ceil(NEAR_FRACTION * capacity))
        return ContactList(
            candidates=candidates,
            touching=flags,
            near=jnp.full((len(positions), room), capacity, jnp.int32),
            near_overflow=jnp.zeros(len(positions), bool),
        )

    def refresh(self, contacts, position, previous_position, radius):
        """``contacts`` with candidates rebuilt at ``position`` [M, N, 3] and their touching flags
        evaluated at ``previous_position``, where the last force evaluation was (jit-able)."""
        from granjax.contact.spring_dashpot import touching

        candidates = jax.vmap(self.rebuild)(position, contacts.candidates)
        flags = touching(self.boundary.displacement_fn(), previous_position, radius, candidates.idx)
        return contacts.set(candidates=candidates, touching=flags)

    def rebuild(self, position, neighbors):
        """Rebuild ``neighbors`` at ``position`` with the same capacity (jit-able)."""
        if self.brute_force:
            return neighbors.set(reference_position=position)
        return self._fns.update(position, neighbors)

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
        1.5x the candidate capacity, twice the near-contact room (outside jit)."""
        extra = 0
        if self.overflowed(contacts.candidates):
            extra = max(1, int(np.ceil(0.5 * self.capacity(contacts) / positions.shape[1])))
        near = self.near_capacity(contacts) * (2 if bool(np.any(np.asarray(contacts.near_overflow))) else 1)
        while True:
            grown = self.allocate_ensemble(positions, radius, extra_capacity=extra, near_capacity=near)
            if not self.overflowed(grown.candidates) and (extra == 0 or self.capacity(grown) > self.capacity(contacts)):
                return grown
            extra = 2 * max(extra, 1)


def _members_candidates(search, positions, radius, first):
    """Every member's candidate list, rebuilt from ``first`` at ``positions`` [M, N, 3], and
    which candidates touch there (compiled once per search and shapes: done op by op, the
    ensemble's set-up lowered ~200 small computations one at a time)."""
    from granjax.contact.spring_dashpot import touching

    candidates = jax.vmap(search.rebuild)(positions, _broadcast(first, positions.shape[0]))
    return candidates, touching(search.boundary.displacement_fn(), positions, radius, candidates.idx)


_members_candidates = compiler.jit(_members_candidates, static_argnums=0)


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
