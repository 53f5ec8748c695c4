"""The Hierarchical Linked Cell method (thesis sec 3.6) for 1/r^s forces, in fixed shapes.

Geometry (SPEC sec 2, our reading of the thesis). The box holds ``3^H`` linked cells per axis
(``3^H x 3^H x 1`` when ``flat``, for thin rings). Every particle has its own hierarchy centred on
its cell: at level h = 1..H the pseudo particles are the ``3^d - 1`` blocks of ``b = 3^(h-1)``
cells per side around the central block of the same size (level 1: the 26 neighbour cells).
The blocks of all levels and the central cell tile the cube of 3^H cells centred on the
particle's cell exactly once (``tests/test_longrange.py`` checks the tables).

* Near field: every other particle of the particle's own cell, and the particles of the 26
  neighbour cells closer than the inner cut-off ``r_ico = l_LC`` (sec 3.6.2), act exactly; they
  are removed from the level-1 pseudo particles, so every pair acts once.
  ``near_field="cells"`` treats the whole 27-cell neighbourhood exactly instead.
* Far field: each pseudo particle acts through its monopole (``order="m"``) or monopole, dipole
  and quadrupole (``"m+q"``) about its centre of |c| (eq 2.13, 2.14); ``"exact"`` replaces every
  pseudo particle by its members (the coverage reference).
* Block moments come from cell moments (segment sums over cell ids) and box-filter sums over the
  cell grid, ``B_(h+1)[x] = B_h[x] + B_h[x + b] + B_h[x + 2b]`` per axis, exact and cheap.
* Periodic: the cell grid is extended past its end by its own cells, their moments taken in the
  unwrapped frame, so the box filter needs no wrapping; pseudo-particle centres are kept
  relative to each block's corner cell, so a block reads the same whichever image a target
  sees. Each other particle acts once, through the image whose cell lies in the cube centred
  on the target's cell (not the particle-centred minimum image of the direct sum).
  ``background=True`` adds the field of a neutralising uniform background over that cube,
  ``+k c_i rho (4 pi/3) delta_i`` with delta_i the offset of i from its cell centre, which
  removes the spurious field of the mean density inside an off-centre cube (SPEC sec 2).
* Walls/open: the grid is extended by empty fringe cells (sec 3.6.4). ``cover="full"`` adds a
  level H + 1 so that the whole box is covered for every particle; ``cover="thesis"`` stops at
  H and leaves part of the box uncovered near walls, as the thesis does.
"""

import dataclasses
import math
import warnings
from dataclasses import dataclass
from functools import cached_property, partial

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import require_choice, require_finite, require_in_range
from granjax.constants import PRECISIONS
from granjax.forces.cells import (
    cell_index,
    cell_ordered_tiles,
    cell_table,
    flat_cell_id,
)
from granjax.forces.direct import _sum_rows
from granjax.forces.kernel import (
    KeptTerms,
    compiled_cache,
    in_precision,
    inverse_power,
    inverse_square,
)
from granjax.forces.multipole import (
    PSEUDO_COLUMNS,
    RAW_MOMENTS,
    expansion,
    pseudo_particles,
    raw_moments,
    translated,
)
from granjax.forces.term import CellTerm, headroom_capacity
from granjax.registry import HLCSettings
from granjax.runtime.memory import FLOAT, INDEX, require_memory

ORDERS = ("m", "m+q", "exact")
NEAR_FIELDS = ("sphere", "cells")
COVERS = ("full", "thesis")
_K = RAW_MOMENTS  # moments per cell
_PSEUDO = PSEUDO_COLUMNS  # columns per pseudo particle


def _offsets(flat):
    """Unit offsets of the pseudo particles around a central block: 26 in 3D, 8 when flat."""
    span = [-1, 0, 1]
    grid = np.array([(i, j, k) for i in span for j in span for k in ([0] if flat else span)])
    return grid[np.any(grid != 0, axis=1)]


@dataclass(frozen=True)
class HLC:
    """Static description of one HLC structure (hashable: it fixes compiled shapes).

    Attributes:
      box: edge lengths [m].
      levels: H, 3^H linked cells per axis (z: 1 cell when flat).
      periodic: periodic box (else walls/open: fringe cells are empty).
      capacity: particle slots per linked cell (near field and "exact").
      order: "m", "m+q" or "exact".
      near_field: "sphere" (inner cut-off, thesis) or "cells" (27 cells exact).
      cover: "full" (whole box for every particle) or "thesis" (walls only).
      background: neutralising background (periodic only; default on when periodic).
      flat: 3^H x 3^H x 1 cells, 8 pseudo particles per level.
      exponent: s of eq 2.1.
      precision: "float64", or "float32" for the whole evaluation (results returned in the
        caller's precision).
    """

    box: tuple
    levels: int
    periodic: bool
    capacity: int
    order: str = "m+q"
    near_field: str = "sphere"
    cover: str = "full"
    background: bool | None = None
    flat: bool = False
    exponent: float = 1.0
    precision: str = "float64"

    def __post_init__(self):
        require_choice("order", self.order, ORDERS)
        require_choice("precision", self.precision, PRECISIONS)
        require_choice("near_field", self.near_field, NEAR_FIELDS)
        require_choice("cover", self.cover, COVERS)
        require_in_range("levels", self.levels, 1, 8)
        object.__setattr__(self, "box", tuple(float(x) for x in np.broadcast_to(np.asarray(self.box, float), (3,))))
        if self.background is None:
            object.__setattr__(self, "background", bool(self.periodic))
        if self.background and not self.periodic:
            raise ValueError("background = True needs periodic = True (a neutralising background fills a periodic box)")
        width = min(self.box[:2]) / 3**self.levels
        if self.flat and self.order != "exact" and self.box[2] > 1.5 * width:
            # measured in a ring: cells 3.6x taller than wide made m+q worse than m (10.7 % against
            # 7.9 % RMS, 51 % with the inner cut-off sphere); about cubic cells give 2.3 %
            warnings.warn(
                f"flat HLC cells are {self.box[2] / width:.2g}x taller than wide (box height {self.box[2]:g} m, cell "
                f"width {width:.3g} m): a tall block is no convergent multipole source for its lateral neighbours "
                "and the far field loses its accuracy; use a box no taller than ~1.5 cell widths or fewer levels",
                stacklevel=2)
        require_memory(
            f"HLC levels = {self.levels} (order = {self.order!r}, cover = {self.cover!r}, capacity = {self.capacity} "
            f"per cell, box {self.box})", self.memory_estimate(),
            "use fewer levels" + (", order = 'm+q' instead of 'exact'" if self.order == "exact" else "")
            + (", cover = 'thesis'" if not self.periodic and self.cover == "full" else "") + " or a smaller box")

    def memory_estimate(self, tile=256):
        """Peak bytes of one evaluation (see :mod:`granjax.runtime.memory`): the far levels' moment grids on
        the cell grid with its fringe (14 float64 moments per cell and XLA's temporaries, 18
        doubles in all; periodic: with the pseudo-particle grids of the levels above the first
        and a grid extended along one axis for a box-filter step) and a tile of targets'
        gathered slots (27 cells, 9 when flat, or every covered cell for "exact", times the
        capacity; ~90 bytes a slot, 60 for "exact"), and the cell table with its members' rows.
        Within 30 % of XLA's memory analysis for H = 2-4, periodic, walls and flat
        (tests/test_first_contact.py)."""
        slots = len(self.covered_offsets) if self.order == "exact" else 1 + len(self.offsets)
        per_slot = 60 if self.order == "exact" else 90
        gathered = tile * slots * self.capacity * per_slot
        if self.order == "exact":
            return gathered
        # the largest periodic box-filter step extends one axis by 2b cells, b = 3^(H-2)
        extended = 1.0 + 2.0 * self.block_sizes[-2] / self.cells[0] if self.far_levels > 1 else 1.0
        grids = self.far_levels + ((self.far_levels - 1) * _PSEUDO / _K + extended if self.periodic else 0)
        # 18 doubles a cell and grid: the 14 moments and XLA's temporaries beside them (fitted)
        table = math.prod(self.cells) * self.capacity * (INDEX + 4 * FLOAT)  # the cell table and its members' rows
        return int(grids * math.prod(self.grid_shape) * 18 * FLOAT) + gathered + table

    # geometry ---------------------------------------------------------------------------
    @property
    def cells(self):
        n = 3**self.levels
        return (n, n, 1 if self.flat else n)

    @property
    def width(self):
        return tuple(b / n for b, n in zip(self.box, self.cells))

    @property
    def inner_cutoff(self):
        """r_ico = smallest linked-cell edge among the divided axes (sec 3.6.2) [m]."""
        return min(self.width[:2] if self.flat else self.width)

    @property
    def far_levels(self):
        """Number of pseudo-particle levels: H, or H + 1 for full cover without periodicity."""
        return self.levels + (1 if (not self.periodic and self.cover == "full") else 0)

    @property
    def block_sizes(self):
        return [3 ** (h - 1) for h in range(1, self.far_levels + 1)]

    @cached_property
    def offsets(self):
        return _offsets(self.flat)

    @cached_property
    def _window(self):
        """The 27 (9 when flat) cell offsets around a target's cell in raster order, the own cell
        in the middle: :attr:`offsets` with the own cell inserted."""
        return np.insert(self.offsets, len(self.offsets) // 2, 0, axis=0)

    @property
    def divided(self):
        """Axes cut into blocks (z is not when flat)."""
        return (True, True, not self.flat)

    @property
    def padding(self):
        """Empty fringe cells added on each side of each axis without periodicity; none when
        periodic, where the moment grids wrap."""
        top = self.block_sizes[-1]
        return tuple((3 * top - 1) // 2 if d and not self.periodic else 0 for d in self.divided)

    @property
    def grid_shape(self):
        """Cells per axis of the moment grids: the cells, plus the fringe without periodicity."""
        return tuple(c + 2 * p for c, p in zip(self.cells, self.padding))

    def block_start(self, h_index, offset):
        """Start of block (level index, unit offset) relative to the target's cell, per axis."""
        b = self.block_sizes[h_index]
        return np.where(self.divided, -(b - 1) // 2 + np.asarray(offset) * b, 0)

    def block_extent(self, h_index):
        b = self.block_sizes[h_index]
        return np.where(self.divided, b, 1)

    @cached_property
    def covered_offsets(self):
        """Every relative cell offset the hierarchy covers, each once, own cell first [K, 3]."""
        parts = [np.zeros((1, 3), int)]
        for h in range(self.far_levels):
            extent = self.block_extent(h)
            local = np.stack(np.meshgrid(*[np.arange(e) for e in extent], indexing="ij"), -1).reshape(-1, 3)
            for o in self.offsets:
                parts.append(self.block_start(h, o) + local)
        return np.concatenate(parts)

    # moments ------------------------------------------------------------------------------
    def cell_of(self, positions):
        """The finest-level cell [N, 3] of each position (:func:`~granjax.forces.cells.cell_index`)."""
        return cell_index(positions, self.width, self.cells)

    def _flat_id(self, cell):
        return flat_cell_id(cell, self.cells)

    def block_moments(self, positions, charges):
        """Moment grids, one per far level, each [14, *grid_shape] (moment-major): at cell x, the
        moments of the block of b^3 cells starting at x (b = 3^(h-1) per divided axis), about the
        box origin.

        ``B_(h+1)[x] = B_h[x] + B_h[x + b] + B_h[x + 2b]`` per divided axis, one windowed sum
        (``reduce_window``, window 3 with dilation b) over all 14 moments. With walls, past the
        fringe are empty cells (padded slices took 2.7x the memory). Periodic: before each axis's
        step the grid is extended along that axis alone by its first 2b cells, their moments
        translated by one box edge (a block starting past the box's end is a block inside it, one
        box further on: the unwrapped frame).

        Measured at H = 3, N = 5832, periodic, in one process: extending all three axes at once
        before the first step (27 -> 35 cells per axis) made every step read 2.2x the cells, and
        its steps as sums of three slices were fused by XLA into their readers (the pseudo-particle
        tables, written transposed) and recomputed there. The per-axis extension with windowed
        sums gives the same moments to 6e-16 and the same forces to 2e-13 of their RMS, and the
        evaluation took 12.0-12.7 against 16.8-18.6 ms ("cells"; "sphere" 23.4-25.7 against
        27.6-30.7 ms, H = 2 level). The wrapped and translated copies before that ran as ~130
        kernels, 7.7-10.9 ms for the moments alone."""
        cell = self.cell_of(positions)
        moments = jnp.stack(raw_moments([positions[:, a] for a in range(3)], charges), axis=1)
        moments = jax.ops.segment_sum(moments, self._flat_id(cell), int(np.prod(self.cells)))
        grid = moments.T.reshape((_K,) + self.cells)
        if not self.periodic:
            grid = jnp.pad(grid, [(0, 0)] + [(p, p) for p in self.padding])
        grids = [grid]
        for b in self.block_sizes[:-1]:
            g = grids[-1]
            for axis in np.flatnonzero(self.divided):
                if self.periodic:
                    edge = np.zeros((3, 1, 1, 1))
                    edge[axis] = self.box[axis]
                    head = translated(jax.lax.slice_in_dim(g, 0, 2 * b, axis=axis + 1), jnp.asarray(edge, g.dtype))
                    g = jnp.concatenate([g, head], axis=axis + 1)
                pad = 0 if self.periodic else 2 * b  # walls: the window reads empty cells past the fringe
                window, padding, dilation = [1] * 4, [(0, 0)] * 4, [1] * 4
                window[axis + 1], padding[axis + 1], dilation[axis + 1] = 3, (0, pad), b
                g = jax.lax.reduce_window(g, 0.0, jax.lax.add, window, (1,) * 4, padding, window_dilation=dilation)
            grids.append(g)
        return [g[(slice(None),) + tuple(slice(0, n) for n in self.grid_shape)] for g in grids]

    def _pseudo_grid(self, moments):
        """Pseudo particles (:func:`~granjax.forces.multipole.pseudo_particles`) [cells, 14] of a block-moment grid
        [14, *grid_shape], their centres relative to :meth:`_origin` of each block: the rows the
        far levels gather."""
        origin = self._grid_origins(self.grid_shape, moments.dtype) if self.periodic else None
        return jnp.stack(pseudo_particles(moments, origin), axis=-1).reshape(-1, _PSEUDO)

    def _grid_origins(self, shape, dtype):
        """:meth:`_origin` [3, *shape] of the blocks starting at every cell of a grid of ``shape``."""
        corner = jnp.stack(jnp.meshgrid(*[jnp.arange(n) for n in shape], indexing="ij"), axis=-1)
        return jnp.moveaxis(self._origin(corner, dtype), -1, 0)

    def _origin(self, start, dtype):
        """The point pseudo-particle centres are given relative to, for blocks starting at cells
        ``start`` [..., 3] (unwrapped): their corner cell's centre when periodic (so that the
        centres do not depend on the image a target reads), else the box origin."""
        if self.periodic:
            return (start + 0.5) * jnp.asarray(self.width, dtype)
        return jnp.zeros(start.shape, dtype)

    def _grid_index(self, start):
        """Flat index into a moment grid of the blocks starting at cells ``start`` [..., 3]."""
        start = _wrap(start, self.cells) if self.periodic else start + jnp.asarray(self.padding, jnp.int32)
        return flat_cell_id(start, self.grid_shape)

    # cell table ----------------------------------------------------------------------------
    def cell_table(self, positions):
        """[cells, capacity] particle indices per cell (N pads) and the largest occupancy."""
        return cell_table(self._flat_id(self.cell_of(positions)), int(np.prod(self.cells)), self.capacity)

    def _neighbour_cells(self, cell, relative):
        """Flat ids [.., K] of cells at ``relative`` [K, 3] offsets, their image shifts [.., K, 3], validity."""
        target = cell[..., None, :] + jnp.asarray(relative, jnp.int32)
        cells = jnp.asarray(self.cells, jnp.int32)
        if self.periodic:
            wrapped = _wrap(target, self.cells)
            image = (target >= cells).astype(jnp.int32) - (target < 0).astype(jnp.int32)
            valid = jnp.ones(target.shape[:-1], bool)
            if self.flat:
                valid = target[..., 2] == 0
        else:
            wrapped = jnp.clip(target, 0, cells - 1)
            image = jnp.zeros_like(target)
            valid = jnp.all((target >= 0) & (target < cells), axis=-1)
        return self._flat_id(wrapped), image * jnp.asarray(self.box), valid

    # forces ----------------------------------------------------------------------------------
    def __call__(self, positions, charges, strength, tile=256):
        """Forces [N, 3], per-particle potentials [N] (energy = sum/2) and the cell overflow flag.

        Targets go in cell order, so that the targets of one tile read the same cells and blocks.
        """
        return in_precision(partial(self._evaluate, tile=tile), self.precision, positions, charges, strength)

    @cached_property
    def _table_offsets(self):
        """For each level above the first (those read from the pseudo-particle tables; level 1
        is the window), [blocks, 3] start of each block relative to the target's cell."""
        return [np.stack([self.block_start(h, o) for o in self.offsets]) for h in range(1, self.far_levels)]

    def _evaluate(self, positions, charges, strength, tile):
        """Per tile of targets: the near field, the level-1 blocks of the "sphere" (their
        moments summed from the near field's gathered members) and the levels above (pseudo
        particles formed once per cell), each summed in one variadic reduction. Pseudo particles
        are read as rows of 14 from one table per level, near-field sources as (x, y, z, c)
        rows; gathering [tile, blocks, 18] moment rows and forming the pseudo particles per
        target (the code before) took ~50 kernels of [tile, blocks] temporaries, 1.4-1.6x the
        time at H = 3, N = 5832."""
        dtype = positions.dtype
        n = positions.shape[0]
        table, occupancy = self.cell_table(positions)
        cell = self.cell_of(positions)
        rest = None
        if self.order != "exact" and self.far_levels > 1:
            # the levels above the first are read as pseudo particles, formed once per cell;
            # materialised: fused into their readers, XLA recomputed the box filter and the
            # pseudo-particle columns for every read. In float64 whatever the precision: the
            # second moments about the box origin cancel by ~(grid / block)^2 in the pseudo
            # particles, which in float32 made the force error 10x larger (1.1e-5 against
            # 1.1e-6 at H = 3, N = 5832); the tables are read in the evaluation's precision
            wide = jnp.promote_types(dtype, jnp.float64)
            grids = self.block_moments(positions.astype(wide), charges.astype(wide))[1:]
            rest = jax.lax.optimization_barrier(tuple(self._pseudo_grid(g).astype(dtype) for g in grids))
        # the cell table's sort: XLA sorts once
        index = cell_ordered_tiles(self._flat_id(cell), int(np.prod(self.cells)), int(min(tile, n)))
        # slot N: padding, zero charge
        sources = jnp.concatenate([jnp.concatenate([positions, charges[:, None]], axis=1), jnp.zeros((1, 4), dtype)])
        cell_rows = sources[table]  # [cells, capacity, 4]; empty slots read row N: zero charge
        ext_cell = jnp.concatenate([cell, jnp.zeros((1, 3), cell.dtype)])
        padded = None if self.order == "exact" else self._padded_cells(cell_rows)

        def one_tile(ids):
            target = [sources[ids, a][:, None] for a in range(3)]
            coupling = strength * sources[ids, 3][:, None]
            at = ext_cell[ids]
            if self.order == "exact":
                parts = [self._near(at, target, coupling, *self._members(at, cell_rows, self.covered_offsets),
                                    self.covered_offsets)[0]]
            else:
                pairs, remaining = self._near(at, target, coupling, *self._neighbourhood(at, padded), self._window)
                parts = [pairs]
                if remaining is not None:  # the sphere's level 1: the 27 window cells, the own one empty
                    start = at[:, None, :] + jnp.asarray(self._window, jnp.int32)
                    parts.append(self._far(target, coupling, pseudo_particles(remaining),
                                           self._origin(start, dtype)))
                for offsets, grid in zip(self._table_offsets, rest or ()):
                    start = at[:, None, :] + jnp.asarray(offsets, jnp.int32)
                    flat = self._grid_index(start)
                    rows = grid[flat]  # [tile, blocks, 14]: one gather of pseudo-particle rows
                    parts.append(self._far(target, coupling, [rows[..., k] for k in range(_PSEUDO)],
                                           self._origin(start, dtype)))
            return tuple(sum(column[1:], column[0]) for column in zip(*parts))

        fx, fy, fz, potential = jax.lax.map(one_tile, index)
        index = index.reshape(-1)
        force = jnp.stack([fx.reshape(-1), fy.reshape(-1), fz.reshape(-1)], axis=1)
        forces = jnp.zeros((n + 1, 3), dtype).at[index].set(force)[:n]
        potentials = jnp.zeros((n + 1,), dtype).at[index].set(potential.reshape(-1))[:n]
        if self.background:
            forces, potentials = self._add_background(positions, charges, strength, forces, potentials)
        return forces, potentials, occupancy > self.capacity

    def _padded_cells(self, cell_rows):
        """The cells' member rows [cells, capacity, 4] as a grid [*cells + 2, capacity, 4], one
        cell wider on each side of each divided axis: periodic, the cells of the opposite side
        with their positions moved by one box edge (the images a target reads there); with
        walls, empty cells (c = 0)."""
        grid = cell_rows.reshape(self.cells + cell_rows.shape[1:])
        for axis in np.flatnonzero(self.divided):
            if self.periodic:
                edge = np.zeros(4)
                edge[axis] = self.box[axis]
                edge = jnp.asarray(edge, grid.dtype)
                low = jax.lax.slice_in_dim(grid, grid.shape[axis] - 1, grid.shape[axis], axis=axis) - edge
                high = jax.lax.slice_in_dim(grid, 0, 1, axis=axis) + edge
                grid = jnp.concatenate([low, grid, high], axis=axis)
            else:
                padding = [(0, 0)] * grid.ndim
                padding[axis] = (1, 1)
                grid = jnp.pad(grid, padding)
        return grid

    def _neighbourhood(self, cell, grid):
        """Source components (3 x [tile, K, capacity]) and charges of the members of the K = 27
        cells around each target's (9 when flat; in the raster of :attr:`_window`, the own cell
        in the middle) from :meth:`_padded_cells`: one window of 3 x 3 x 3 cells a target, read
        at its own cell, where gathering each of the 27 cells computed its wrapped index and
        image shift. At H = 3, N = 5832, periodic, in one process (medians of 9, four rounds):
        "cells" 6.2-7.2 against 6.7-8.2 ms, "sphere" 25.6-26.6 against 30.3-30.9 ms, float32
        5.6-6.4 against 7.2-8.6 ms, H = 2 0.87-0.98x; the open cube (N = 2e4) and the flat ring
        level."""
        window = tuple(3 if d else 1 for d in self.divided)
        numbers = jax.lax.GatherDimensionNumbers(offset_dims=(1, 2, 3, 4, 5), collapsed_slice_dims=(),
                                                 start_index_map=(0, 1, 2))
        rows = jax.lax.gather(grid, cell.astype(jnp.int32), numbers, window + grid.shape[3:], mode="clip")
        rows = rows.reshape((rows.shape[0], -1) + grid.shape[3:])  # [tile, 27 (9), capacity, 4]
        return [rows[..., a] for a in range(3)], rows[..., 3]

    def _members(self, cell, cell_rows, relative):
        """As :meth:`_neighbourhood` for any ``relative`` offsets (the "exact" cover): each cell
        gathered whole from ``cell_rows`` [cells, capacity, 4], its image shift added; cells
        outside walls read as empty."""
        neighbours, shift, valid = self._neighbour_cells(cell, relative)
        rows = cell_rows[neighbours]  # [tile, K, capacity, 4]: one gather of whole cells
        source = [rows[..., a] + shift[..., a:a + 1].astype(rows.dtype) for a in range(3)]
        return source, jnp.where(valid[..., None], rows[..., 3], 0.0)

    def _near(self, cell, target, coupling, source, member_charges, relative):
        """Exact pair sums [tile] x 4 (force components, potential) of the tile's targets with the
        members of the cells at ``relative`` offsets, and, for the "sphere", the moments [14] x
        [tile, K] of the members each target leaves to the multipoles (those outside the inner
        cut-off) in the cells at ``relative``, about those cells' :meth:`_origin` (None
        otherwise). The own cell's are zero (its members all act exactly), so it forms an empty
        pseudo particle.

        ``target`` (3 x [tile, 1]), ``coupling`` k c_i [tile, 1]; ``source`` (3 x [tile, K,
        capacity]) and ``member_charges`` the members of those cells (:meth:`_neighbourhood`,
        :meth:`_members`), empty slots with c = 0, read a whole cell at a time (gathered row by
        row through the table, "cells" took 1.05-1.11x as long at H = 3, N = 5832, three runs).
        The target itself is left out by r = 0 (:meth:`_pair`), empty slots and neutral members by
        c = 0."""
        dtype = target[0].dtype
        # empty slots (row N at the origin, c = 0) are masked, not only weighted by zero: a target
        # within ~1e-100 m of the origin's image would give them 0 x inf
        use = member_charges != 0.0
        d = [target[a][..., None] - source[a] for a in range(3)]
        r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        remaining = None
        if self.order != "exact" and self.near_field == "sphere":
            own = np.all(np.asarray(relative) == 0, axis=1)  # the target's cell
            exact = use & (jnp.asarray(own)[:, None] | (r2 < self.inner_cutoff**2))
            # the level-1 blocks are these cells without their exact members; the table holds
            # every member (capacity >= occupancy, else the overflow flag), so their moments
            # are summed here rather than subtracted from the cell moments (the own cell's are 0)
            left = use & ~exact
            reference = self._origin(cell[:, None, :] + jnp.asarray(relative, jnp.int32), dtype)
            local = [source[a] - reference[..., a:a + 1] for a in range(3)]
            moments = raw_moments(local, jnp.where(left, member_charges, 0.0))
            # one variadic reduction over the slots: 14 sums re-derived the pair geometry each
            shape = moments[0].shape
            remaining = [m.reshape(shape[:-1]) for m in _sum_rows(tuple(m.reshape(-1, shape[-1]) for m in moments))]
            use = exact
        pair = self._pair(d, r2, coupling[..., None] * member_charges, use)
        return _sum_rows(tuple(x.reshape(x.shape[0], -1) for x in pair)), remaining

    def _pair(self, d, r2, coupling, mask):
        """Force components and potentials (four arrays) of pairs at separations ``d`` (3 arrays)."""
        ok = mask & (r2 > 0.0)
        safe = jnp.where(ok, r2, 1.0)
        s = self.exponent
        inv = inverse_power(safe, s)
        coupling = jnp.where(ok, coupling, 0.0)
        g = -s * coupling * inv * inverse_square(inv, safe, s)
        return g * d[0], g * d[1], g * d[2], -coupling * inv

    def _far(self, target, coupling, pseudo, reference):
        """Row sums [tile] x 4 (force components, potential) of the multipole terms of pseudo
        particles ``pseudo`` (:func:`~granjax.forces.multipole.pseudo_particles`: 14 columns [tile, P], centres relative
        to ``reference`` [tile, P, 3]) on targets ``target`` (3 x [tile, 1]) with ``coupling``
        k c_i [tile, 1]: eq 2.13 (m) and 2.14 (m+q)."""
        occupied = pseudo[0] > 0.5
        d = [target[a] - reference[..., a] - pseudo[2 + a] for a in range(3)]
        r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        occupied = occupied & (r2 > 0.0)
        safe_r2 = jnp.where(occupied, r2, 1.0)
        weight = jnp.where(occupied, coupling, 0.0)
        terms = expansion(d, safe_r2, pseudo, self.exponent, quadrupole=self.order == "m+q")
        return _sum_rows(tuple(weight * sum(term[k] for term in terms) for k in range(4)))

    def _add_background(self, positions, charges, strength, forces, potentials):
        density = jnp.sum(charges) / float(np.prod(self.box))
        centre = (self.cell_of(positions) + 0.5) * jnp.asarray(self.width, positions.dtype)
        offset = positions - centre
        forces = forces + strength * charges[:, None] * density * (4.0 * math.pi / 3.0) * offset
        potentials = potentials - strength * charges * density * (2.0 * math.pi / 3.0) * jnp.sum(offset**2, axis=1)
        return forces, potentials


def _wrap(index, size):
    """``index mod size`` per axis for integer cells ``index`` [..., 3] at most one box outside
    it (-size <= index < 2 size, true of every offset the hierarchy reads), by selects: x86 has no
    vector integer division, and the int64 remainders of the cell offsets took ~1/8 of an H = 3
    evaluation."""
    size = jnp.asarray(size, index.dtype)
    return jnp.where(index < 0, index + size, jnp.where(index >= size, index - size, index))


def choose_levels(number, flat=False, particles_per_cell=10.0):
    """Smallest H with at most ``particles_per_cell`` particles per linked cell on average."""
    for levels in range(1, 9):
        cells = 9**levels if flat else 27**levels
        if number / cells <= particles_per_cell:
            return levels
    return 8


def hlc(positions, charges, strength, *, box, periodic, levels=None, order="m+q",
        near_field="sphere", cover="full", background=None, flat=False, exponent=1.0):
    """Long-range forces [N, 3] by the HLC method (see the module doc for every option).

    ``levels`` defaults to the smallest H with <= 10 particles per cell (the thesis keeps ~10).
    Positions must lie in [0, box). For forces to a given accuracy use
    :func:`granjax.forces.p3m.p3m`, which chooses its parameters for a tolerance.
    """
    require_finite("positions", positions)
    require_finite("charges", charges)
    positions = np.asarray(positions, dtype=float)
    box_array = np.broadcast_to(np.asarray(box, dtype=float), (3,))
    outside = np.any((positions < 0.0) | (positions >= box_array), axis=1)
    if np.any(outside):
        k = int(np.argmax(outside))
        raise ValueError(f"positions[{k}] = {positions[k].tolist()} lies outside the box [0, {box_array.tolist()}); "
                         "allowed: 0 <= x < box")
    levels = choose_levels(len(positions), flat) if levels is None else int(levels)
    structure = HLC(tuple(box_array), levels, periodic, capacity=1, order=order, near_field=near_field,
                    cover=cover, background=background, flat=flat, exponent=exponent)

    def build():
        return HLCTerm(structure).with_capacity(headroom_capacity([int(structure.cell_table(jnp.asarray(positions))[1])]))

    return kept.evaluate((len(positions), structure), build, positions, charges, strength)[0]


@dataclass(frozen=True)
class HLCTerm(CellTerm):
    """The HLC method as a run's long-range term (scene ``method = "hlc"``); ``structure`` is an
    :class:`HLC` whose cell capacity grows when a cell overflows."""

    Settings = HLCSettings

    structure_type = HLC

    @classmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        """Levels ``settings.levels`` (0: at most 10 particles per cell on average, and never
        cells narrower than a particle) and 1.5x the fullest cell of any member as capacity."""
        flat = settings.flat
        lateral = min(box[:2]) if flat else min(box)
        levels = settings.levels or choose_levels(positions.shape[1], flat)
        while not settings.levels and levels > 1 and lateral / 3**levels < 2.0 * radius:
            levels -= 1
        structure = HLC(tuple(box), levels, periodic, capacity=1, order=settings.order,
                        near_field=settings.near_field, cover=settings.cover,
                        background=settings.background and periodic, flat=flat, precision=settings.precision)
        occupancies = [int(structure.cell_table(jnp.asarray(x))[1]) for x in positions]
        return cls(dataclasses.replace(structure, capacity=headroom_capacity(occupancies)))


compiled = compiled_cache(64)
kept = KeptTerms()  # the public hlc's terms, per shapes and options

hlc.kept = kept  # hlc.kept.clear() makes the next call build afresh
