"""The cell-list candidate search against an independent all-pairs count (numpy) and jax-md's list."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from granjax import initial
from granjax.boundary import Boundary
from granjax.contact import cell_list
from granjax.contact.neighbors import ContactSearch

DIAMETER = 1e-3


def all_pairs_within(position, box, reach, periodic):
    """Every pair (i < j) closer than ``reach``, by numpy over all N^2 pairs."""
    separation = position[:, None, :] - position[None, :, :]
    if periodic:
        separation -= box * np.round(separation / box)
    close = np.sum(separation**2, axis=-1) < reach**2
    i, j = np.nonzero(np.triu(close, 1))
    return set(zip(i.tolist(), j.tolist()))


def listed_pairs(candidates, number):
    idx = np.asarray(candidates.idx)
    kept = idx[0] < number
    assert np.all(idx[1][kept] < number) and np.all(idx[:, ~kept] == number)
    pairs = [tuple(sorted(p)) for p in idx[:, kept].T.tolist()]
    assert len(pairs) == len(set(pairs)), "a pair listed twice"
    return set(pairs)


def gas(number, box, kind, seed=0):
    boundary = Boundary(kind, box)
    return boundary, np.asarray(initial.random_gas(jax.random.PRNGKey(seed), jnp.full((number,), 0.5 * DIAMETER), boundary))


@pytest.mark.parametrize("kind, box", [
    ("periodic", (0.012, 0.012, 0.012)),  # 8 cells a side: the half stencil
    ("periodic", (0.012, 0.012, 0.0025)),  # 1 cell along z: the cells around repeat, full stencil
    ("periodic", (0.012, 0.0035, 0.012)),  # 2 cells along y
    ("walls", (0.012, 0.012, 0.004)),
])
def test_every_pair_within_reach_is_listed_once(kind, box):
    number = int(0.15 * np.prod(box) / (np.pi / 6 * DIAMETER**3))  # nu = 0.15
    boundary, position = gas(number, box, kind)
    search = ContactSearch(boundary, cutoff=DIAMETER, skin=0.5 * DIAMETER)
    expected = all_pairs_within(position, np.asarray(box), 1.5 * DIAMETER, kind == "periodic")
    assert len(expected) > number // 4
    assert listed_pairs(search.allocate(jnp.asarray(position)), number) == expected


def test_open_space_lists_spheres_that_left_the_box():
    """Open space: spheres outside the box fall into its edge cells and keep their partners."""
    boundary, position = gas(400, (0.01, 0.01, 0.01), "open")
    position = position * np.array([1.4, 1.0, 1.0]) - np.array([0.002, 0.0, 0.0])  # some out on both sides
    search = ContactSearch(boundary, cutoff=DIAMETER, skin=DIAMETER)
    expected = all_pairs_within(position, None, 2 * DIAMETER, False)
    assert listed_pairs(search.allocate(jnp.asarray(position)), 400) == expected


def test_same_pairs_as_jax_md():
    from granjax._jax_md import partition

    boundary, position = gas(2000, (0.02, 0.02, 0.02), "periodic", seed=3)
    reach = 1.5 * DIAMETER
    jax_md_list = partition.neighbor_list(boundary.displacement_fn(), np.asarray(boundary.box), r_cutoff=reach,
                                          dr_threshold=0.0, format=partition.OrderedSparse).allocate(jnp.asarray(position))
    ours = ContactSearch(boundary, cutoff=DIAMETER, skin=0.5 * DIAMETER).allocate(jnp.asarray(position))
    assert listed_pairs(ours, 2000) == listed_pairs(jax_md_list, 2000)


def test_too_little_room_is_flagged_never_silent():
    boundary, position = gas(1000, (0.015, 0.015, 0.015), "periodic")
    search = ContactSearch(boundary, cutoff=DIAMETER, skin=0.5 * DIAMETER)
    reach, displacement = 1.5 * DIAMETER, boundary.displacement_fn()
    build = jax.jit(cell_list.build, static_argnums=(1, 2, 3, 4, 5))
    roomy, (examined, pairs) = build(jnp.asarray(position), search.grid, reach, displacement, 4000, 40000)
    assert not bool(roomy.overflow) and int(examined) < 40000 and int(pairs) < 4000
    examined, pairs = int(examined), int(pairs)
    assert not bool(build(jnp.asarray(position), search.grid, reach, displacement, pairs, examined)[0].overflow)
    assert bool(build(jnp.asarray(position), search.grid, reach, displacement, pairs - 1, examined)[0].overflow)
    assert bool(build(jnp.asarray(position), search.grid, reach, displacement, pairs, examined - 1)[0].overflow)


def test_running_sum_is_the_cumulative_sum():
    values = np.random.default_rng(0).integers(0, 40, (3, 1001))
    np.testing.assert_array_equal(np.asarray(cell_list.running_sum(jnp.asarray(values))), np.cumsum(values, axis=-1))
