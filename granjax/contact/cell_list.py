"""Contact candidates from a sorted cell list: every pair closer than cutoff + skin, each once.

The particles are sorted by cell (cells at least cutoff + skin wide), so each cell's particles
lie in one contiguous range of the sorted order. A particle's candidates are then the ranges of
the cells around it: with cells of a diameter and a half and a gas at nu = 0.076 a cell holds
~0.5 spheres, so a fixed table of slots per cell (jax-md's cell list) is mostly padding, and a
rebuild spent ~3 us a particle on it (N = 3200: 10 ms, here ~0.6 ms; see
benchmarks/contact_step.py). Here the ranges are laid end to end in a fixed number of
``slots`` with no padding (a running count of their lengths places each range; one more finds
the range of each slot), their distances are taken, and the pairs within reach are compacted
into the list's ``capacity``. Where either is too small the overflow flag is set: the driver
grows both and redoes the block, so no pair is ever lost.

Each pair is found once: from the lower-ranked particle of a shared cell, or through a half
stencil of 13 neighbour cells when every periodic axis has at least 3 cells (with fewer the
cells around repeat, and all 26 are visited with a rank test instead).
"""

import itertools
import math
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from granjax._jax_md import dataclasses
from granjax.boundary import squared_length
from granjax.forces.cells import cell_index, cell_order, flat_cell_id


def running_sum(values, block=16):
    """Inclusive running sum of non-negative integers ``values`` [..., L] along the last axis (int32).

    ``jnp.cumsum`` lowers to a reduce-window cascade of a dozen kernels that costs ~5 ns an
    element on a CPU. Here the sum inside blocks of 16 is one small matrix product with a
    triangular matrix of ones (exact: integers below 2^53) and the running sum covers only the
    block totals."""
    *lead, length = values.shape
    pad = [(0, 0)] * len(lead) + [(0, (-length) % block)]
    blocks = jnp.pad(values.astype(float), pad).reshape(*lead, -1, block)
    inside = (blocks @ jnp.triu(jnp.ones((block, block)))).astype(jnp.int32)
    totals = inside[..., -1]
    before = jnp.cumsum(totals, axis=-1, dtype=jnp.int32) - totals
    return (inside + before[..., None]).reshape(*lead, -1)[..., :length]


@dataclasses.dataclass
class CandidateList:
    """Candidate pairs of one system (or of each member, with a leading member axis).

    Attributes:
      idx: [2, P] the pairs, each once, in the order found; entries equal to N pad.
      reference_position: [N, 3] the positions the list was built at [m].
      overflow: True when the pairs in reach outnumbered P or the cells' ranges the slots.
      slots: how many candidates (the cells' ranges laid end to end) a build can examine.
    """

    idx: jax.Array
    reference_position: jax.Array
    overflow: jax.Array
    slots: int = dataclasses.static_field()

    @property
    def did_buffer_overflow(self):
        return self.overflow


@dataclass(frozen=True)
class CellGrid:
    """The cells a box is cut into for a reach ``reach`` [m] (static: it fixes shapes).

    Attributes:
      cells: cells per axis, each at least ``reach`` wide (one where the box is narrower).
      width: cell edge lengths [m].
      periodic: whether the cells wrap around the box.
      offsets: [K, 3] the neighbour cells visited from each particle's cell, its own first.
      half: True when the offsets are a half stencil (each neighbouring pair of cells once).
    """

    cells: tuple
    width: tuple
    periodic: bool
    offsets: tuple
    half: bool

    @classmethod
    def of(cls, box, reach, periodic):
        box = np.asarray(box, float)
        cells = np.maximum(1, np.floor(box / reach)).astype(int)
        # along an axis of 1 or 2 periodic cells, -1 and +1 (and 0) are the same cell
        distinct = [[-1, 0, 1][(1 if periodic and c < 3 else 0):(2 if periodic and c == 1 else 3)] for c in cells]
        half = not periodic or bool(np.all(cells >= 3))
        full = [o for o in itertools.product(*distinct) if any(o)]
        # the half stencil: the offsets that come first in lexicographic order against their mirror
        around = [o for o in full if o > tuple(-d for d in o)] if half else full
        return cls(tuple(int(c) for c in cells), tuple(float(w) for w in box / cells), bool(periodic),
                   ((0, 0, 0), *around), half)

    @property
    def count(self):
        return math.prod(self.cells)


def build(position, grid, reach, displacement, capacity, slots):
    """:class:`CandidateList` of the pairs closer than ``reach`` [m] at ``position`` [N, 3],
    found through ``grid`` (jit-able; ``capacity`` pairs and ``slots`` candidates are static).

    ``displacement(Ra, Rb)`` is the boundary's (minimum image when periodic). Returns the list
    and (candidates examined, pairs found), the two numbers its capacities must hold.
    """
    n = position.shape[0]
    cells = np.asarray(grid.cells, np.int32)
    offsets = np.asarray(grid.offsets, np.int32)
    around_count = len(grid.offsets)
    cell = cell_index(position, jnp.asarray(grid.width), grid.cells)
    order, sorted_ids = cell_order(flat_cell_id(cell, cells), grid.count)
    count = jnp.zeros(grid.count, jnp.int32).at[sorted_ids].add(1)
    start = running_sum(count) - count
    rank = jnp.arange(n, dtype=jnp.int32)

    around = cell[order][:, None, :] + offsets[None]  # [N, K, 3]
    if grid.periodic:
        # one period at most, so a compare beats an integer remainder
        around, inside = jnp.where(around < 0, around + cells, jnp.where(around >= cells, around - cells, around)), True
    else:
        inside = jnp.all((around >= 0) & (around < cells), axis=-1)
        around = jnp.clip(around, 0, cells - 1)
    neighbour = flat_cell_id(around, cells)
    first = start[neighbour].at[:, 0].set(rank + 1)  # in its own cell a particle looks only ahead
    length = jnp.where(inside, count[neighbour], 0).at[:, 0].add(-(rank + 1 - start[sorted_ids]))
    first, length = first.ravel(), length.ravel()

    # the ranges end to end: slot s belongs to the last range that begins at or before it
    ends = running_sum(length)
    begins = ends - length
    examined = ends[-1]
    beginning_here = jnp.zeros(slots, jnp.int32).at[begins].add(1, mode="drop")
    slot = jnp.arange(slots, dtype=jnp.int32)
    used = slot < examined
    which = jnp.where(used, running_sum(beginning_here) - 1, 0)
    a = which // around_count
    b = jnp.where(used, first[which] + slot - begins[which], 0)
    if not grid.half:
        used = used & (b > a)
    ordered = position[order]
    within = used & (squared_length(displacement(ordered[a], ordered[b])) < reach**2)

    found = running_sum(within)
    place = jnp.where(within, found - 1, capacity)
    idx = jnp.full((2, capacity), n, jnp.int32).at[:, place].set(jnp.stack([order[a], order[b]]), mode="drop")
    pairs = found[-1] if slots else jnp.asarray(0, jnp.int32)
    overflow = (examined > slots) | (pairs > capacity)
    return CandidateList(idx=idx, reference_position=position, overflow=overflow, slots=slots), (examined, pairs)
