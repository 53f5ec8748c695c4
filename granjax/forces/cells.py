"""Linked cells in fixed shapes: the one binning of positions into cells, and the cell tables and
cell-ordered tiles built on it, shared by the cell-based long-range methods and the analysis."""

import jax.numpy as jnp
import numpy as np


def cell_index(positions, width, cells):
    """Integer cell (int32) [..., 3] of positions [..., 3] (in m) in a grid from the origin of
    ``cells`` cells per axis (3 ints, or one for a cube), each ``width`` [m] (3 or one) wide.
    Positions on or past the far edge (rounding) go to the last cell, never outside the grid."""
    upper = jnp.asarray(cells, jnp.int32) - 1
    return jnp.clip(jnp.floor(positions / jnp.asarray(width)).astype(jnp.int32), 0, upper)


def flat_cell_id(cell, cells):
    """Row-major flat id of integer cells [..., 3] in a grid of ``cells`` (3 ints); numpy arrays
    give numpy ids, JAX arrays JAX ids."""
    _, ny, nz = cells
    return (cell[..., 0] * ny + cell[..., 1]) * nz + cell[..., 2]


def cell_counts(positions, box, cells):
    """Particles in each cell [prod(cells)] (numpy) of host positions [N, 3] in a box ``box``
    [m] (3 or one) cut into ``cells`` (3 ints) cells."""
    cells = tuple(int(c) for c in np.broadcast_to(cells, (3,)))
    width = np.broadcast_to(np.asarray(box, float), (3,)) / np.asarray(cells)
    ids = np.asarray(flat_cell_id(cell_index(jnp.asarray(positions), width, cells), cells))
    return np.bincount(ids, minlength=int(np.prod(cells)))


def cell_order(ids, cells):
    """Particle indices [N] (int32) sorted by their flat cell ids ``ids`` [N] in [0, cells),
    stably (by index within a cell), and the sorted ids.

    One sort of the combined keys ``id N + index``: XLA's CPU sort of keys with a value array
    (``argsort``) took ~7x as long (N = 5832: 1.8 against 0.26 ms; N = 1e5: 26.6 against 5.1 ms).
    The keys are int64 when ``cells N`` does not fit in int32.
    """
    n = ids.shape[0]
    dtype = jnp.int32 if cells * max(n, 1) < 2**31 else jnp.int64
    key = jnp.sort(ids.astype(dtype) * n + jnp.arange(n, dtype=dtype))
    return (key % n).astype(jnp.int32), (key // n).astype(jnp.int32)


def cell_ordered_tiles(ids, cells, tile):
    """Particle indices in cell order (:func:`cell_order`) as tiles [T, tile] of neighbouring
    targets, the last tile padded with N."""
    n = ids.shape[0]
    padded = -(-n // tile) * tile
    return jnp.concatenate([cell_order(ids, cells)[0], jnp.full((padded - n,), n, jnp.int32)]).reshape(-1, tile)


def cell_table(ids, cells, capacity):
    """Particle indices per cell, ``[cells, capacity]`` padded with N, and the fullest cell's count.

    ``ids`` [N] are flat cell ids in [0, cells). A cell holding more than ``capacity`` particles
    keeps only the first ``capacity``; callers compare the returned count with their capacity and
    report an overflow (never a silent loss).
    """
    n = ids.shape[0]
    order, sorted_ids = cell_order(ids, cells)
    count = jnp.bincount(ids, length=cells)
    start = jnp.cumsum(count) - count
    slot = jnp.arange(n) - start[sorted_ids]
    table = jnp.full((cells, capacity), n, dtype=jnp.int32)
    table = table.at[sorted_ids, jnp.minimum(slot, capacity - 1)].set(
        jnp.where(slot < capacity, order, n).astype(jnp.int32), mode="drop"
    )
    return table, jnp.max(count)
