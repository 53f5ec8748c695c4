"""The short-range half of an Ewald split: erfc-screened 1/r pairs through a linked-cell table.

``phi_s(r) = -k c_i c_j erfc(r/2r_s)/r`` (shifted to vanish at r_c) acts exactly between every
pair closer than the cut-off r_c; both P3M (:mod:`granjax.forces.p3m`) and PME
(:mod:`granjax.forces.pme`) add a mesh for the smooth rest. Pairs are found in cells at least
r_c wide (27 neighbour cells), through the nearest image in periodic boxes; a cell fuller than
the table's capacity raises the overflow flag, so no pair is lost silently.
"""

import math
from dataclasses import dataclass
from functools import cached_property

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import require_in_range
from granjax.boundary import minimum_image
from granjax.forces.cells import cell_table
from granjax.forces.direct import _sum_rows
from granjax.forces.kernel import reciprocal_sqrt

_STENCIL = np.array([-1, 0, 1])


def _erfc(x, gauss):
    """erfc(x) for x >= 0 from exp(-x^2), Abramowitz & Stegun 7.1.26 (absolute error < 1.5e-7).

    Cheaper than jax.scipy.special.erfc inside the pair loop, where exp(-x^2) is needed anyway.
    """
    t = 1.0 / (1.0 + 0.3275911 * x)
    return t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429)))) * gauss


@dataclass(frozen=True)
class ScreenedPairs:
    """Static description of the short-range sum (hashable: it fixes compiled shapes).

    Attributes:
      box: edge lengths [m]; positions lie in [0, box).
      split: Gaussian split scale r_s [m] (Ewald's alpha = 1/(2 r_s)).
      cutoff: r_c [m].
      capacity: particle slots per cell.
      periodic: pairs through the nearest image (r_c at most box/3, so the 27 cells are distinct).
    """

    box: tuple
    split: float
    cutoff: float
    capacity: int
    periodic: bool = False

    def __post_init__(self):
        object.__setattr__(self, "box", tuple(float(x) for x in np.broadcast_to(np.asarray(self.box, float), (3,))))
        require_in_range("split", self.split, 0.0, low_open=True)
        require_in_range("cutoff", self.cutoff, 0.0, low_open=True)
        require_in_range("capacity", self.capacity, 1)
        if self.periodic and min(self.cells) < 3:
            raise ValueError(f"cutoff = {self.cutoff:.4g} m is out of range for a periodic box {list(self.box)}: the "
                             f"27 neighbour cells must be distinct; allowed: (0, {min(self.box) / 3:.4g}] m (box/3)")

    @property
    def cells(self):
        """Linked cells per axis, each at least r_c wide."""
        return tuple(max(1, int(b // self.cutoff)) for b in self.box)

    def occupancy(self, positions):
        """The fullest cell's count for host positions [N, 3] (numpy)."""
        cells = np.asarray(self.cells)
        cell = np.clip(np.floor(np.asarray(positions) / (np.asarray(self.box) / cells)).astype(int), 0, cells - 1)
        return int(np.bincount(np.ravel_multi_index(cell.T, self.cells)).max())

    def _cell(self, positions):
        width = jnp.asarray(self.box) / jnp.asarray(self.cells)
        return jnp.clip(jnp.floor(positions / width).astype(jnp.int32), 0, jnp.asarray(self.cells) - 1)

    def _flat_id(self, cell):
        _, ny, nz = self.cells
        return (cell[..., 0] * ny + cell[..., 1]) * nz + cell[..., 2]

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

    def __call__(self, positions, charges, strength, tile=128):
        """Exact erfc-screened forces [N, 3], potentials [N] of all pairs closer than r_c
        (through the nearest image when periodic) and the cell overflow flag.

        Targets in cell order (neighbouring targets read the same source blocks), each against
        the ``27 x capacity`` slots of its neighbour cells gathered as contiguous blocks;
        coordinates split into components. This beat cell-against-cell blocks, which pay for the
        empty slots of the target cells too (1.9 s against 3.7 s at N = 1e5, 20 slots per cell).
        """
        table, occupancy = self.cell_table(positions)
        n = positions.shape[0]
        cells, capacity = table.shape
        # slot N (and the extra empty cell) holds a zero charge far from everything
        slots = jnp.concatenate([table, jnp.full((1, capacity), n, jnp.int32)])
        ext_positions = jnp.concatenate([positions, jnp.full((1, 3), 1e3 * max(self.box), positions.dtype)])
        ext_charges = jnp.concatenate([charges, jnp.zeros((1,), charges.dtype)])
        cell_positions, cell_charges = ext_positions[slots], ext_charges[slots]  # [cells + 1, capacity, (3)]
        ids = self._flat_id(self._cell(positions))
        order = jnp.argsort(ids)
        padded = -(-n // tile) * tile
        targets = jnp.concatenate([order, jnp.full((padded - n,), n)]).reshape(-1, tile)
        target_cells = jnp.concatenate([ids, jnp.full((1,), cells)])[targets]
        neighbours = jnp.asarray(np.concatenate([self.neighbour_cells, np.full((1, 27), cells)]))
        split = 2.0 * self.split
        # phi_s shifted to vanish at r_c: a pair crossing the cut-off leaves the energy continuous
        edge = math.erfc(self.cutoff / split) / self.cutoff

        def one(i, cell):
            source = cell_positions[neighbours[cell]].reshape(-1, 3)
            d = [ext_positions[i, a] - source[:, a] for a in range(3)]
            if self.periodic:
                d = [minimum_image(component, side) for component, side in zip(d, self.box)]
            r2 = d[0] ** 2 + d[1] ** 2 + d[2] ** 2
            use = (r2 < self.cutoff**2) & (r2 > 0.0)
            inverse = reciprocal_sqrt(jnp.where(use, r2, 1.0))
            scaled = r2 * inverse / split
            gauss = jnp.exp(-scaled * scaled)
            coupling = jnp.where(use, strength * ext_charges[i] * cell_charges[neighbours[cell]].reshape(-1), 0.0)
            screened = -coupling * _erfc(scaled, gauss) * inverse  # phi_s = erfc(r/2r_s)/r
            # F_i = k c_i c_j phi_s'(r) d/r
            g = (screened - coupling * gauss * (2.0 / (math.sqrt(math.pi) * split))) * inverse**2
            return g * d[0], g * d[1], g * d[2], screened + coupling * edge

        def block(x):
            # one variadic reduction of the four sums (3.5x faster with granjax's XLA flags than
            # four sums, each of which recomputed the pair terms)
            *force, potential = _sum_rows(jax.vmap(one)(*x))
            return jnp.stack(force, axis=1), potential

        force, potential = jax.lax.map(block, (targets, target_cells))
        index = targets.reshape(-1)
        forces = jnp.zeros((n + 1, 3), force.dtype).at[index].set(force.reshape(-1, 3))[:n]
        potentials = jnp.zeros((n + 1,), potential.dtype).at[index].set(potential.reshape(-1))[:n]
        if self.periodic:
            # the neutralising background inside r_c takes its share of the shift, so that the
            # energy of a homogeneous system is not offset by N n (4 pi/3) r_c^3 times the shift
            background = edge * 4.0 * math.pi / 3.0 * self.cutoff**3 / math.prod(self.box) * jnp.sum(charges)
            potentials = potentials - strength * charges * background
        return forces, potentials, occupancy > self.capacity

