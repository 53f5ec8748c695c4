"""Impulse multiple time stepping of the long-range force (r-RESPA): order, energy, bookkeeping."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.contact.neighbors import ContactSearch
from granjax.dynamics.integrator import VelocityVerlet
from granjax.dynamics.simulation import simulate
from granjax.forces.central import CentralBody
from granjax.forces.direct import DirectTerm
from granjax.forces.model import ForceModel, Parameters
from granjax.state import ParticleState

BODY = CentralBody(1.0, 0.05, (5.0, 5.0, 5.0))    # G M_c = 1: the orbital period at R = 1 is 2 pi
RADII = (1.0, 1.3, 1.7)


def moons(every, steps_per_orbit=2000):
    """Three mutually attracting moons (k m = 3e-3 G M_c) on slightly eccentric orbits: the
    central pull is the fast force, their mutual gravity the slow one, as in a ring."""
    boundary = Boundary("walls", (10.0, 10.0, 10.0))
    angle = np.array([0.0, 2.0, 4.0])
    radius = np.asarray(RADII)
    position = np.asarray(BODY.centre) + np.stack([radius * np.cos(angle), radius * np.sin(angle),
                                                   0.05 * np.sin(3 * angle)], axis=1)
    speed = 1.05 / np.sqrt(radius)
    velocity = np.stack([-speed * np.sin(angle), speed * np.cos(angle), np.zeros(3)], axis=1)
    states = jax.tree_util.tree_map(lambda x: x[None], ParticleState.create(
        jnp.asarray(position), jnp.asarray(velocity), 0.01, 1.0))
    search = ContactSearch(boundary, cutoff=0.02, skin=0.01, brute_force=True)
    forces = ForceModel(boundary, DirectTerm(), BODY, long_range_every=every)
    integrator = VelocityVerlet(boundary, search, forces, 2.0 * np.pi / steps_per_orbit)
    neighbors = search.allocate_ensemble(states.position, states.radius)
    params = Parameters(SpringDashpot.from_restitution(jnp.ones(1), jnp.ones(1)), jnp.full(1, 3e-3))
    return integrator, integrator.initialize(states, neighbors, params), neighbors, params


def orbit(every, orbits=3, record_every=80):
    integrator, states, neighbors, params = moons(every)
    records = round(orbits * 2000 / record_every)
    states, _, recorded = simulate(integrator, states, neighbors, params, records=records,
                                   record_every=record_every, records_per_block=records)
    energy = recorded["kinetic_energy"][0] + recorded["potential_energy"][0] + recorded["external_energy"][0]
    return np.asarray(states.position[0]), energy


def test_outer_kicks_are_second_order_in_the_outer_step():
    """r-RESPA is a second-order splitting in the outer step K dt: against every-step forces at
    the same inner dt the position error grows as K^2 (ratio 4 per doubling; [3, 5] allows the
    next order at K dt = 2 pi / 125). A first-order scheme (force held for K steps) would give 2."""
    reference, _ = orbit(1)
    errors = [np.max(np.abs(orbit(k)[0] - reference)) for k in (4, 8, 16)]
    assert errors[0] > 1e-12  # above round-off: the ratios measure the scheme
    for coarse, fine in zip(errors[1:], errors[:-1]):
        assert 3.0 < coarse / fine < 5.0


def test_outer_kicks_keep_the_energy_bounded():
    """Symplectic: the total energy at K = 16 wobbles, within 5x the every-step wobble, about
    its initial value and does not drift (last orbit's mean against the first's)."""
    _, exact = orbit(1, orbits=6)
    _, split = orbit(16, orbits=6)
    scale = abs(exact[0])
    wobble = np.max(np.abs(exact - exact[0])) / scale
    assert np.max(np.abs(split - split[0])) / scale < 5.0 * wobble
    third = len(split) // 6
    assert abs(np.mean(split[-third:]) - np.mean(split[:third])) / scale < wobble


def test_records_must_fall_on_outer_steps():
    integrator, states, neighbors, params = moons(8)
    with pytest.raises(ValueError, match="record_every = 12 .* long_range_every = 8"):
        simulate(integrator, states, neighbors, params, records=1, record_every=12, records_per_block=1)
    with pytest.raises(ValueError, match="long_range_every = 0"):
        ForceModel(integrator.boundary, DirectTerm(), BODY, long_range_every=0)
