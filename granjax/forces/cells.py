"""Linked-cell tables in fixed shapes, shared by the cell-based long-range methods."""

import jax.numpy as jnp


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
