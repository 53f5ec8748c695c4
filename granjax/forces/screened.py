"""The short-range half of an Ewald split: erfc-screened 1/r pairs, through a linked-cell table
or a pair list kept between steps.

``phi_s(r) = -k c_i c_j erfc(r/2r_s)/r`` (shifted to vanish at r_c) acts exactly between every
pair closer than the cut-off r_c; both P3M (:mod:`granjax.forces.p3m`) and PME
(:mod:`granjax.forces.pme`) add a mesh for the smooth rest. Pairs are found in cells at least
r_c + skin wide (27 neighbour cells), through the nearest image in periodic boxes; a cell fuller
than the table's capacity raises the overflow flag, so no pair is lost silently.

A run keeps a :class:`PairList` (a Verlet list): each particle's partners within r_c + skin,
rebuilt from the cells only once some particle has moved more than skin/2 since the last build.
Between builds every pair closer than r_c is in the list, and a step reads ~K partners a
particle instead of the 27 x capacity cell slots (at N = 5832 and tolerance 1e-3: 60 against
459, of which ~33 lie inside r_c).
"""

import math
from dataclasses import dataclass
from functools import cached_property

import jax
import jax.numpy as jnp
import numpy as np

from granjax._jax_md import dataclasses
from granjax._validation import require_in_range
from granjax.boundary import minimum_image
from granjax.forces.cells import (
    cell_counts,
    cell_index,
    cell_ordered_tiles,
    cell_table,
    flat_cell_id,
)
from granjax.forces.direct import _sum_rows
from granjax.forces.kernel import screened_pair
from granjax.runtime import compiler
from granjax.runtime.memory import FLOAT, require_memory

_STENCIL = np.array([-1, 0, 1])
LIST_TILE = 2048  # targets per pass over a pair list


@dataclasses.dataclass
class PairList:
    """The pairs one member's short-range sum reads between rebuilds (a Verlet list).

    Attributes:
      neighbours: [N, K] each particle's partners within r_c + skin at the last build, in
        cell-slot order (N pads); K is the list's room.
      reference: [N, 3] positions at the last build [m].
      fullest: the most partners a particle had at any build (sizes a grown list).
      overflow: True once a build found a particle with more than K partners or a cell fuller
        than the table's capacity; the block is then redone with more room.
    """

    neighbours: jax.Array
    reference: jax.Array
    fullest: jax.Array
    overflow: jax.Array


@dataclass(frozen=True)
class ScreenedPairs:
    """Static description of the short-range sum (hashable: it fixes compiled shapes).

    Attributes:
      box: edge lengths [m]; positions lie in [0, box).
      split: Gaussian split scale r_s [m] (Ewald's alpha = 1/(2 r_s)).
      cutoff: r_c [m].
      capacity: particle slots per cell.
      periodic: pairs through the nearest image (r_c + skin at most box/3, so the 27 cells are
        distinct).
      skin: extra reach of a :class:`PairList` [m] (0: no list, pairs from the cells each call).
    """

    box: tuple
    split: float
    cutoff: float
    capacity: int
    periodic: bool = False
    skin: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "box", tuple(float(x) for x in np.broadcast_to(np.asarray(self.box, float), (3,))))
        require_in_range("split", self.split, 0.0, low_open=True)
        require_in_range("cutoff", self.cutoff, 0.0, low_open=True)
        require_in_range("capacity", self.capacity, 1)
        require_in_range("skin", self.skin, 0.0)
        if self.periodic and min(self.cells) < 3:
            name = "cutoff + skin" if self.skin else "cutoff"
            raise ValueError(f"{name} = {self.reach:.4g} m is out of range for a periodic box {list(self.box)}: the 27 "
                             f"neighbour cells must be distinct; allowed: (0, {min(self.box) / 3:.4g}] m (box/3)")

    @property
    def reach(self):
        """r_c + skin [m]: how far a cell's neighbours reach."""
        return self.cutoff + self.skin

    @property
    def cells(self):
        """Linked cells per axis, each at least r_c + skin wide."""
        return tuple(max(1, int(b // self.reach)) for b in self.box)

    @staticmethod
    def largest_skin(box, cutoff, fraction, periodic=True):
        """``fraction`` r_c, less where a periodic box has no room for it (r_c + skin <= box/3) [m]."""
        skin = fraction * cutoff
        return max(0.0, min(skin, min(box) / 3.0 * (1.0 - 1e-9) - cutoff)) if periodic else skin

    def occupancy(self, positions):
        """The fullest cell's count for host positions [N, 3] (numpy)."""
        return int(cell_counts(positions, self.box, self.cells).max())

    def _cell(self, positions):
        return cell_index(positions, jnp.asarray(self.box) / jnp.asarray(self.cells), self.cells)

    def _flat_id(self, cell):
        return flat_cell_id(cell, self.cells)

    def cell_table(self, positions):
        """[cells, capacity] particle indices per short-range cell (N pads) and the fullest count."""
        return cell_table(self._flat_id(self._cell(positions)), int(np.prod(self.cells)), self.capacity)

    @cached_property
    def neighbour_cells(self):
        """[cells, 27] flat ids of each short-range cell's neighbours; outside the box: the empty cell ``cells``."""
        grid = np.stack(np.meshgrid(*[np.arange(c) for c in self.cells], indexing="ij"), -1).reshape(-1, 1, 3)
        relative = np.stack(np.meshgrid(_STENCIL, _STENCIL, _STENCIL, indexing="ij"), -1).reshape(1, -1, 3)
        target = grid + relative
        if self.periodic:
            return np.asarray(self._flat_id(np.mod(target, np.asarray(self.cells))))
        inside = np.all((target >= 0) & (target < np.asarray(self.cells)), axis=-1)
        return np.where(inside, np.asarray(self._flat_id(target)), int(np.prod(self.cells)))

    @cached_property
    def _neighbours(self):
        """:attr:`neighbour_cells` with a last row for the empty cell (the padding targets')."""
        cells = int(np.prod(self.cells))
        return np.concatenate([self.neighbour_cells, np.full((1, 27), cells)]).astype(np.int32)

    def _displacements(self, target, sources):
        """Components of ``target`` [3] minus ``sources`` [S, 3] (nearest image when periodic) and r^2."""
        d = [target[a] - sources[:, a] for a in range(3)]
        if self.periodic:
            d = [minimum_image(component, side) for component, side in zip(d, self.box)]
        return d, d[0] ** 2 + d[1] ** 2 + d[2] ** 2

    def _pair_terms(self, d, r2, coupling):
        """(F_x, F_y, F_z [N], phi_s [J]) on a target from sources at displacements ``d`` [m]
        with squared distances ``r2`` and couplings k c_i c_j: the screened force and the
        shifted potential of the pairs closer than r_c (the others give zeros)."""
        use = (r2 < self.cutoff**2) & (r2 > 0.0)
        coupling = jnp.where(use, coupling, 0.0)
        # phi_s = erfc(r/2r_s)/r: the Ewald kernel at alpha = 1/(2 r_s)
        g, screened = screened_pair(jnp.where(use, r2, 1.0), coupling, 1.0 / (2.0 * self.split))
        return g * d[0], g * d[1], g * d[2], screened + coupling * self._edge

    @property
    def _edge(self):
        # phi_s shifted to vanish at r_c: a pair crossing the cut-off leaves the energy continuous
        return math.erfc(self.cutoff / (2.0 * self.split)) / self.cutoff

    def __call__(self, positions, charges, strength, neighbours=None, tile=128):
        """Exact erfc-screened forces [N, 3], potentials [N] of all pairs closer than r_c
        (through the nearest image when periodic) and the cell overflow flag.

        With ``neighbours`` (a :class:`PairList`'s [N, K] partners, valid at ``positions``) each
        particle reads its K partners (the flag is then False: the list carries its own).
        Without, targets go in cell order (neighbouring targets read the same source blocks),
        each against the ``27 x capacity`` slots of its neighbour cells gathered as contiguous
        blocks, coordinates split into components. This beat cell-against-cell blocks, which
        pay for the empty slots of the target cells too (1.9 s against 3.7 s at N = 1e5, 20
        slots per cell).
        """
        if neighbours is None:
            forces, potentials, overflow = self._from_cells(positions, charges, strength, tile)
        else:
            forces, potentials = self._from_list(positions, charges, strength, neighbours)
            overflow = jnp.zeros((), bool)
        if self.periodic:
            # the neutralising background inside r_c takes its share of the shift, so that the
            # energy of a homogeneous system is not offset by N n (4 pi/3) r_c^3 times the shift
            background = self._edge * 4.0 * math.pi / 3.0 * self.cutoff**3 / math.prod(self.box) * jnp.sum(charges)
            potentials = potentials - strength * charges * background
        return forces, potentials, overflow

    def _padded(self, positions, charges):
        """[N + 1, 4] rows (x, y, z, c); row N, the padding, holds a zero charge far away."""
        rows = jnp.concatenate([positions, charges[:, None]], axis=1)
        return jnp.concatenate([rows, jnp.asarray([[1e3 * max(self.box)] * 3 + [0.0]], rows.dtype)])

    def _from_cells(self, positions, charges, strength, tile):
        table, occupancy = self.cell_table(positions)
        n = positions.shape[0]
        cells, capacity = table.shape
        # slot N (and the extra empty cell) holds a zero charge far from everything
        slots = jnp.concatenate([table, jnp.full((1, capacity), n, jnp.int32)])
        padded_rows = self._padded(positions, charges)
        cell_positions, cell_charges = padded_rows[slots, :3], padded_rows[slots, 3]  # [cells + 1, capacity, (3)]
        ids = self._flat_id(self._cell(positions))
        targets = cell_ordered_tiles(ids, cells, tile)
        target_cells = jnp.concatenate([ids, jnp.full((1,), cells, ids.dtype)])[targets]
        neighbours = jnp.asarray(self._neighbours)

        def one(i, cell):
            d, r2 = self._displacements(padded_rows[i, :3], cell_positions[neighbours[cell]].reshape(-1, 3))
            return self._pair_terms(d, r2, strength * padded_rows[i, 3] * cell_charges[neighbours[cell]].reshape(-1))

        def block(x):
            # one variadic reduction of the four sums (3.5x faster with granjax's XLA flags than
            # four sums, each of which recomputed the pair terms)
            *force, potential = _sum_rows(jax.vmap(one)(*x))
            return jnp.stack(force, axis=1), potential

        force, potential = jax.lax.map(block, (targets, target_cells))
        index = targets.reshape(-1)
        forces = jnp.zeros((n + 1, 3), force.dtype).at[index].set(force.reshape(-1, 3))[:n]
        potentials = jnp.zeros((n + 1,), potential.dtype).at[index].set(potential.reshape(-1))[:n]
        return forces, potentials, occupancy > self.capacity

    def _from_list(self, positions, charges, strength, neighbours, tile=LIST_TILE):
        # targets in tiles of thousands, one fused loop each: at N = 5832 (62 partners) 3.5 ms
        # in tiles of 2048, 4.1 in tiles of 1024, 4.7 all at once (the cells: 17-27 ms); at
        # N = 1e5 the temporaries stay at 52 MB where one pass needed 457 MB (measured)
        rows = self._padded(positions, charges)
        n, room = neighbours.shape
        padded = -(-n // tile) * tile
        targets = jnp.concatenate([jnp.arange(n, dtype=jnp.int32), jnp.full((padded - n,), n, jnp.int32)])
        partners = jnp.concatenate([neighbours, jnp.full((padded - n, room), n, jnp.int32)])

        def one(target, listed):
            source = rows[listed]
            d, r2 = self._displacements(target, source)
            return self._pair_terms(d, r2, strength * target[3] * source[:, 3])

        def block(x):
            *force, potential = _sum_rows(jax.vmap(one)(rows[x[0]], x[1]))
            return jnp.stack(force, axis=1), potential

        force, potential = jax.lax.map(block, (targets.reshape(-1, tile), partners.reshape(-1, tile, room)))
        return force.reshape(-1, 3)[:n], potential.reshape(-1)[:n]

    # pair lists --------------------------------------------------------------------------------
    def _partners(self, positions, rows, tile=128):
        """[N, rows] partners of each particle within r_c + skin (N pads; in cell-slot order),
        the most partners any particle has and the fullest cell's count. Targets go in cell
        order, so that a tile reads the same cells (in index order the build took 1.28x longer
        at N = 1e5 in the open cube, 533 against 685 ms; level at N = 5832).

        The list is compacted without a scatter or a cumulative sum (XLA's CPU cumsum is a
        windowed sum, ~4.5 ns a slot; the scatter of 27 x capacity slots a target ~3.5 ns a
        slot): each slot's rank among a target's partners comes from two small products with
        triangular matrices of ones (within a cell, then across the 27 cells; exact in float32,
        the counts are small integers), and output slot m reads the partner of rank m, found by
        counting the cells and then the slots whose ranks lie below m. The contact search's
        :func:`granjax.contact.cell_list.running_sum` is the same device; called here (float64 products
        and a cumsum over the block totals) the build took 1.3x as long at N = 5832. The same lists as the
        cumsum and scatter, 2.2-2.8x faster at N = 5832 (15-20 against 37-55 ms, one process)."""
        table, occupancy = self.cell_table(positions)
        n = positions.shape[0]
        cells, capacity = table.shape
        slots = jnp.concatenate([table, jnp.full((1, capacity), n, jnp.int32)])
        padded_positions = self._padded(positions, jnp.zeros(n, positions.dtype))[:, :3]
        cell_positions = padded_positions[slots]  # [cells + 1, capacity, 3]: a cell's members in one read
        neighbours = jnp.asarray(self._neighbours)
        inclusive = jnp.triu(jnp.ones((capacity, capacity), jnp.float32))  # ranks up to a slot, within a cell
        exclusive = jnp.triu(jnp.ones((27, 27), jnp.float32), 1)  # partners in the cells before a cell
        rank = jnp.arange(rows, dtype=jnp.float32)

        def block(targets, target_cells):
            around = neighbours[target_cells]  # [T, 27]
            source = slots[around]  # [T, 27, capacity]
            d = [padded_positions[targets, a][:, None, None] - cell_positions[around][..., a] for a in range(3)]
            if self.periodic:
                d = [minimum_image(component, side) for component, side in zip(d, self.box)]
            r2 = d[0] ** 2 + d[1] ** 2 + d[2] ** 2
            partner = (r2 < self.reach**2) & (source != targets[:, None, None]) & (source < n)
            within = partner.astype(jnp.float32) @ inclusive  # [T, 27, capacity]: rank + 1 of each slot in its cell
            count = within[..., -1]
            first = count @ exclusive  # [T, 27]: rank of each cell's first partner
            total = first[:, -1] + count[:, -1]
            # the cell holding rank m: the number of cells whose partners all rank below m
            cell = jnp.minimum(jnp.sum(first[:, None, :] + count[:, None, :] <= rank[:, None], axis=2), 26)
            local = rank - jnp.take_along_axis(first, cell, axis=1)
            slot = jnp.sum(jnp.take_along_axis(within, cell[..., None], axis=1) <= local[..., None], axis=2)
            listed = jnp.take_along_axis(source.reshape(source.shape[0], -1),
                                         cell * capacity + jnp.minimum(slot, capacity - 1), axis=1)
            return jnp.where(rank < total[:, None], listed, n), total.astype(jnp.int32)

        ids = self._flat_id(self._cell(positions))
        targets = cell_ordered_tiles(ids, cells, tile)
        target_cells = jnp.concatenate([ids, jnp.full((1,), cells, ids.dtype)])[targets]
        partners, count = jax.lax.map(lambda x: block(*x), (targets, target_cells))
        partners = jnp.zeros((n + 1, rows), jnp.int32).at[targets.reshape(-1)].set(partners.reshape(-1, rows))[:n]
        return partners, jnp.max(count), occupancy

    def pair_list(self, positions, rows=None):
        """A :class:`PairList` built at ``positions`` [N, 3] (outside jit), with room for
        ``rows`` partners a particle (default: 1.25x the most found there, plus one, as jax-md's
        neighbour lists)."""
        positions = jnp.asarray(positions)
        if rows is None:
            rows = max(2, int(1.25 * int(_partners(self, positions, 1)[1])) + 1)
        # the list, and a tile's gathered rows and pair terms (~10 doubles a slot) in its sum
        require_memory(f"a short-range pair list of N = {len(positions)} with room for {rows} partners "
                       f"(r_c + skin = {self.reach:.4g} m)", len(positions) * rows * 4 + LIST_TILE * rows * 10 * FLOAT,
                       "lower long_range.skin (0: no list, the cells each step)")
        partners, most, occupancy = _partners(self, positions, int(rows))
        return PairList(partners, positions, most, (most > rows) | (occupancy > self.capacity))

    def refreshed(self, pair_list, positions):
        """``pair_list`` rebuilt at ``positions`` [N, 3] once some particle has moved more than
        skin/2 since its last build, else unchanged (jit-able; under ``vmap`` the rebuild would
        run every call, so members go one by one)."""

        def rebuild(old):
            rows = old.neighbours.shape[-1]
            partners, most, occupancy = self._partners(positions, rows)
            return PairList(partners, positions, jnp.maximum(old.fullest, most),
                            old.overflow | (most > rows) | (occupancy > self.capacity))

        moved = jax.vmap(self._displacements)(positions, pair_list.reference[:, None, :])[1]
        return jax.lax.cond(jnp.max(moved) > (0.5 * self.skin) ** 2, rebuild, lambda old: old, pair_list)


_partners = compiler.jit(ScreenedPairs._partners, static_argnums=(0, 2))
