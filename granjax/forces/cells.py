"""Linked-cell tables in fixed shapes, shared by the cell-based long-range methods."""

import jax.numpy as jnp


def cell_table(ids, cells, capacity):
    """Particle indices per cell, ``[cells, capacity]`` padded with N, and the fullest cell's count.

    ``ids`` [N] are flat cell ids in [0, cells). A cell holding more than ``capacity`` particles
    keeps only the first ``capacity``; callers compare the returned count with their capacity and
    report an overflow (never a silent loss).
    """
    n = ids.shape[0]
    order = jnp.argsort(ids, stable=True)
    sorted_ids = ids[order]
    count = jnp.bincount(ids, length=cells)
    start = jnp.cumsum(count) - count
    slot = jnp.arange(n) - start[sorted_ids]
    table = jnp.full((cells, capacity), n, dtype=jnp.int32)
    table = table.at[sorted_ids, jnp.minimum(slot, capacity - 1)].set(
        jnp.where(slot < capacity, order, n).astype(jnp.int32), mode="drop"
    )
    return table, jnp.max(count)
