"""Initial conditions: no overlaps, the requested volume fraction, exact temperature, zero momentum."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from granjax import initial
from granjax.analysis import observables
from granjax.boundary import Boundary

RADIUS = 5e-4


def min_distance(position, boundary):
    d = position[:, None] - position[None]
    if boundary.kind == "periodic":
        box = np.asarray(boundary.box)
        d -= box * np.round(d / box)
    r = np.linalg.norm(d, axis=-1)
    return np.min(r + np.eye(len(position)) * 1e9)


@pytest.mark.parametrize("kind", ["periodic", "walls"])
def test_random_gas_has_no_overlaps_and_is_uniform(kind):
    n = 2000
    side = initial.box_side(n, RADIUS, 0.152)
    boundary = Boundary(kind, (side,) * 3)
    position = np.asarray(initial.random_gas(jax.random.PRNGKey(3), jnp.full((n,), RADIUS), boundary))
    assert min_distance(position, boundary) >= 2 * RADIUS
    assert np.all(boundary.contains(position))
    if kind == "walls":
        assert position.min() >= RADIUS and position.max() <= side - RADIUS
    # uniform: counts in 8 octants agree with a multinomial (each ~ n/8, sd ~ sqrt(n/8 * 7/8))
    octant = (position > 0.5 * side).astype(int) @ np.array([1, 2, 4])
    counts = np.bincount(octant, minlength=8)
    assert np.all(np.abs(counts - n / 8) < 4.5 * np.sqrt(n / 8 * 7 / 8))
    np.testing.assert_allclose(initial.volume_fraction(np.full(n, RADIUS), boundary), 0.152, rtol=1e-12)


def test_random_gas_is_reproducible():
    boundary = Boundary("periodic", (0.01,) * 3)
    radius = jnp.full((100,), RADIUS)
    a = initial.random_gas(jax.random.PRNGKey(7), radius, boundary)
    b = initial.random_gas(jax.random.PRNGKey(7), radius, boundary)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("lattice", [initial.cubic_lattice, initial.hcp_lattice])
def test_lattices_fit_without_overlap(lattice):
    n = 500
    side = initial.box_side(n, RADIUS, 0.3)
    boundary = Boundary("periodic", (side,) * 3)
    position = np.asarray(lattice(n, RADIUS, boundary))
    assert position.shape == (n, 3)
    assert min_distance(position, boundary) >= 2 * RADIUS
    assert np.all(boundary.contains(position))


def test_hcp_has_twelve_nearest_neighbours():
    n = 3000
    boundary = Boundary("periodic", (initial.box_side(n, RADIUS, 0.5),) * 3)
    position = np.asarray(initial.hcp_lattice(n, RADIUS, boundary))
    d = np.linalg.norm(position[:, None] - position[None], axis=-1) + 1e9 * np.eye(n)
    nearest = d.min()
    inner = np.all((position > 3 * nearest) & (position < np.asarray(boundary.box) - 3 * nearest), axis=1)
    coordination = np.sum(d[inner] < 1.01 * nearest, axis=1)
    assert inner.sum() > 10 and np.all(coordination == 12)


def test_maxwellian_has_exact_temperature_and_zero_momentum():
    mass = jnp.asarray(np.random.default_rng(0).uniform(1e-6, 3e-6, 4000))
    velocity = initial.maxwellian_velocities(jax.random.PRNGKey(0), mass, 9.5e-5)
    np.testing.assert_allclose(observables.granular_temperature(velocity, mass), 9.5e-5, rtol=1e-12)
    assert np.max(np.abs(observables.momentum(velocity, mass))) < 1e-13 * float(jnp.sum(mass)) * 1e-2
    # Gaussian: per-component kurtosis of sqrt(m/<m>) v is 3 within sampling error (sd ~ sqrt(24/n))
    scaled = np.asarray(velocity * jnp.sqrt(mass / jnp.mean(mass))[:, None]).ravel()
    kurtosis = np.mean(scaled**4) / np.mean(scaled**2) ** 2
    assert abs(kurtosis - 3.0) < 4 * np.sqrt(24 / scaled.size)


def test_dense_request_is_rejected():
    with pytest.raises(ValueError, match="volume_fraction"):
        initial.box_side(1000, RADIUS, 0.64)


@pytest.mark.parametrize("kind", ["periodic", "walls"])
def test_mixed_radii_are_placed_without_overlap(kind):
    """Ten large spheres among 1500 small ones: the search reaches a large diameter, so the
    small spheres' overlaps are judged by their own radii; every pair is then checked here by
    brute force in numpy, periodic images included."""
    number = 1500
    radius = np.full(number, 1.5e-4)
    radius[:10] = 1.2e-3
    side = 0.014
    boundary = Boundary(kind, (side,) * 3)
    placed = np.asarray(initial.random_gas(jax.random.PRNGKey(11), jnp.asarray(radius), boundary))
    if kind == "walls":
        assert np.all(placed >= radius[:, None]) and np.all(placed <= side - radius[:, None])
    d = placed[:, None] - placed[None]
    if kind == "periodic":
        d -= side * np.round(d / side)
    gap = np.linalg.norm(d, axis=-1) - (radius[:, None] + radius[None]) + 1e9 * np.eye(number)
    assert gap.min() >= 0.0
