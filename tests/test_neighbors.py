"""Neighbour-list overflow is detected and recovered: no contact is ever lost."""

import jax
import jax.numpy as jnp
import numpy as np

import granjax
from granjax import initial
from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.contact.neighbors import ContactSearch
from granjax.dynamics.integrator import VelocityVerlet
from granjax.dynamics.simulation import simulate
from granjax.forces.model import ForceModel, Parameters
from granjax.state import ParticleState

RADIUS = 5e-4
MASS = 1.0472e-6


def imploding_gas(number=300, side=0.012, seed=1):
    """A dilute gas whose particles all fly towards the box centre: local density soars."""
    boundary = Boundary("walls", (side,) * 3)
    key = jax.random.PRNGKey(seed)
    position = initial.random_gas(key, jnp.full((number,), RADIUS), boundary)
    inward = 0.5 * side - position
    velocity = 0.05 * inward / jnp.linalg.norm(inward, axis=1, keepdims=True)
    state = ParticleState.create(position, velocity, RADIUS, MASS)
    return boundary, jax.tree_util.tree_map(lambda a: a[None], state)


def run(boundary, states, search, steps=3000, record_every=100):
    dt = 1e-3 / 50
    integrator = VelocityVerlet(boundary, search, ForceModel(boundary), dt)
    params = jax.tree_util.tree_map(lambda a: a[None], Parameters(SpringDashpot.from_restitution(0.8, 1e-3), jnp.zeros(())))
    neighbors = search.allocate_ensemble(states.position, states.radius)
    capacity, room = search.capacity(neighbors), search.near_capacity(neighbors)
    states = integrator.initialize(states, neighbors, params)
    states, neighbors, records = simulate(
        integrator, states, neighbors, params, records=steps // record_every, record_every=record_every,
        records_per_block=5,
    )
    return states, records, (capacity, room), (search.capacity(neighbors), search.near_capacity(neighbors))


def test_overflow_recovers_every_contact():
    boundary, states = imploding_gas()
    listed = ContactSearch(boundary, cutoff=2 * RADIUS, skin=0.5 * RADIUS, capacity_multiplier=1.0)
    brute = ContactSearch(boundary, cutoff=2 * RADIUS, skin=0.5 * RADIUS, brute_force=True)
    final, records, first_capacity, last_capacity = run(boundary, states, listed)
    reference, reference_records, _, _ = run(boundary, states, brute)
    # the compression overflowed the first candidate list and the first room for pairs near contact
    assert last_capacity[0] > first_capacity[0] and last_capacity[1] > first_capacity[1]
    np.testing.assert_array_equal(records["collisions"], reference_records["collisions"])
    assert records["collisions"][0, -1] > 100
    np.testing.assert_allclose(final.position, reference.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(records["kinetic_energy"], reference_records["kinetic_energy"], rtol=1e-9)


def test_vmapped_members_match_single_runs():
    """Members of an ensemble evolve as they would alone: 4 members spread over the 2 test devices,
    so each device steps 2 of them as one flat system with a shared rebuild decision. The
    collision counts are equal and the energies agree to rounding (1e-12): a shared rebuild
    orders a list differently, which changes a sum only for a sphere touching three others."""
    scene = granjax.demo_scene().replace(
        particles={"number": 200}, integration={"duration": 0.02, "equilibration": 0.0, "record_every": 100},
        ensemble={"members": 4},
    )
    both = granjax.run(scene)
    for member in range(4):
        alone = granjax.run(scene.replace(particles={"seed": member}, ensemble={"members": 1}))
        np.testing.assert_array_equal(both["collisions"][member], alone["collisions"][0])
        np.testing.assert_allclose(both["kinetic_energy"][member], alone["kinetic_energy"][0], rtol=1e-12)


def test_a_search_first_used_inside_jit_still_allocates_outside():
    """A search whose first rebuild happens inside a trace (a step's) allocates outside jit
    afterwards (after an overflow, on resume) to the same list: nothing traced is kept."""
    boundary = Boundary("periodic", (0.02, 0.02, 0.02))
    positions = jnp.asarray(np.random.default_rng(0).uniform(0, 0.02, (500, 3)))
    contacts = ContactSearch(boundary, 0.001, 0.0005).allocate(positions)
    fresh = ContactSearch(boundary, 0.001, 0.0005)
    rebuilt = jax.jit(fresh.rebuild)(positions, contacts)
    allocated = fresh.allocate(positions)
    assert np.array_equal(np.asarray(rebuilt.idx), np.asarray(allocated.idx))


def test_grown_lists_never_shrink():
    """Room grown after an overflow is sized on the current positions, but never below what the
    list had: a list allocated on a compressed gas (every particle within a third of the box's
    centre) and grown for its near-contact room on the dilute gas keeps its candidate capacity
    and cell slots, doubles the near room, and its reach is as strongly typed as a step's (a
    weakly typed one would compile the step once more)."""
    boundary, states = imploding_gas()
    search = ContactSearch(boundary, cutoff=2 * RADIUS, skin=0.5 * RADIUS)
    centre = 0.5 * boundary.box[0]
    compressed = search.allocate_ensemble(centre + (states.position - centre) / 3.0, states.radius)
    dilute = search.allocate_ensemble(states.position, states.radius)
    assert search.capacity(dilute.candidates) < search.capacity(compressed.candidates)
    full = compressed.set(near_overflow=jnp.ones_like(compressed.near_overflow))
    grown = search.grown(full, states.position, states.radius)
    assert search.capacity(grown.candidates) == search.capacity(compressed.candidates)
    assert grown.candidates.slots >= compressed.candidates.slots
    assert search.near_capacity(grown) == 2 * search.near_capacity(compressed)
    assert not grown.reach_left.weak_type and grown.reach_left.dtype == states.position.dtype
