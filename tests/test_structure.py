"""Density dispersion, friends-of-friends clusters and the regime classifier on known configurations."""

import numpy as np

from granjax import initial
from granjax.analysis import structure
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


def _uniform(rng, number, draws):
    return rng.uniform(0.0, 1.0, (draws, number, 3))


def test_long_wave_amplitudes_of_an_uncorrelated_gas_are_one():
    rng = np.random.default_rng(3)
    positions = _uniform(rng, 500, 200)
    velocities = rng.normal(0.0, 2.0, positions.shape)
    # per draw: S(k) the mean of 3 exponential variables (variance 1/3), the shear mode of 6 (1/6)
    assert abs(structure.density_mode(positions, 1.0).mean() - 1.0) < 4 * np.sqrt(1 / 3 / 200)
    assert abs(structure.shear_mode(positions, velocities, 1.0).mean() - 1.0) < 4 * np.sqrt(1 / 6 / 200)


def test_planted_density_wave_and_shear_flow_give_their_amplitudes():
    rng = np.random.default_rng(4)
    number, draws, amplitude, flow = 20000, 4, 0.5, 0.5
    # density 1 + A cos(2 pi x) along x by rejection sampling
    samples = []
    for _ in range(draws):
        x = rng.uniform(0, 1, (4 * number, 3))
        keep = rng.uniform(0, 1 + amplitude, 4 * number) < 1 + amplitude * np.cos(2 * np.pi * x[:, 0])
        samples.append(x[keep][:number])
    positions = np.stack(samples)
    expected = 1 + (number - 1) * amplitude**2 / 12
    # the coherent sum N A/2 carries a noise of sqrt(N/2): relative error A sqrt(N/2)/(3 S) per draw
    sigma = amplitude * np.sqrt(number / 2) / 3 / np.sqrt(draws)
    assert abs(structure.density_mode(positions, 1.0).mean() - expected) < 4 * sigma

    positions = _uniform(rng, number, draws)
    velocities = rng.normal(0.0, 1.0, positions.shape)
    velocities[..., 0] += flow * np.sin(2 * np.pi * positions[..., 1])
    temperature = 1.0 + flow**2 / 6  # the flow adds U^2/2 to one of three components
    expected = 1 + number * flow**2 / (24 * temperature)
    # cross term of the coherent N U/2 with the thermal noise sqrt(N T/2), relative 4 sqrt(T/2N)/U
    sigma = expected * 4 * np.sqrt(0.5 / number) / flow / np.sqrt(draws)
    assert abs(structure.shear_mode(positions, velocities, 1.0).mean() - expected) < 4 * sigma
