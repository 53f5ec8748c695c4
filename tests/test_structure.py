"""Density dispersion, friends-of-friends clusters and the regime classifier on known configurations."""

import numpy as np

from granjax import initial, structure
from granjax.boundary import Boundary


def gas(number=1000, side=0.02, radius=5e-4, seed=0):
    import jax
    import jax.numpy as jnp

    boundary = Boundary("periodic", (side,) * 3)
    return np.asarray(initial.random_gas(jax.random.PRNGKey(seed), jnp.full((number,), radius), boundary))


def test_dispersion_of_poisson_points_is_one():
    rng = np.random.default_rng(1)
    values = [structure.count_dispersion(rng.uniform(0, 1, (4000, 3)), 1.0, 5) for _ in range(20)]
    # mean of 20 draws: 1 within 4 standard errors sqrt(2/125)/sqrt(20)
    assert abs(np.mean(values) - 1.0) < 4 * np.sqrt(2 / 125) / np.sqrt(20)


def test_clusters_of_a_chain_and_isolated_grains():
    radius = 0.01
    chain = np.array([[0.1 + 2 * radius * i, 0.5, 0.5] for i in range(5)])  # touching in a row
    isolated = np.array([[0.8, 0.8, 0.8], [0.2, 0.9, 0.1]])
    wrapped = np.array([[0.995, 0.3, 0.3], [0.005 + 0.01, 0.3, 0.3]])  # touching across the boundary
    labels, sizes = structure.clusters(np.vstack([chain, isolated, wrapped]), 1.0, 2.05 * radius)
    assert list(sizes) == [5, 2, 1, 1]
    assert len(set(labels[:5])) == 1 and labels[7] == labels[8]


def test_regimes_of_constructed_configurations():
    radius, side = 5e-4, 0.02
    homogeneous = gas(radius=radius, side=side)
    assert structure.cooling_regime(homogeneous, side, radius) == "homogeneous"
    # a density wave: 600 of 1000 particles squeezed into a slab a quarter of the box thick
    squeezed = homogeneous.copy()
    squeezed[:600, 0] = 0.25 * side * (squeezed[:600, 0] / side)
    assert structure.cooling_regime(squeezed, side, radius) == "inhomogeneous"
    # an agglomerate: 200 grains on a touching cubic block
    block = (np.indices((6, 6, 6)).reshape(3, -1).T[:200] * 2.0 * radius) + 0.3 * side
    clumped = np.vstack([homogeneous[:800], block])
    assert structure.cooling_regime(clumped, side, radius) == "agglomerate"


def test_onset_time():
    t = np.arange(10.0)
    ratio = np.array([1.0, 1.01, 0.99, 1.2, 1.0, 1.3, 1.4, 1.6, 1.9, 2.0])
    assert structure.onset_time(t, ratio, np.full(10, 0.05)) == 5.0  # the lone spike at 3 does not count
    assert np.isnan(structure.onset_time(t, np.ones(10), np.full(10, 0.05)))
