"""The short-range pair list (a Verlet list) of P3M and PME: complete against a brute-force
search until it is rebuilt, the cell sum's forces, overflow raised, and a run that keeps it
follows a run that does not."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import granjax
from granjax import runner
from granjax.dynamics.simulation import simulate
from granjax.forces.p3m import P3MTerm, for_tolerance
from granjax.forces.pme import PME, PMETerm
from granjax.forces.screened import ScreenedPairs
from tests.reference import clustered_gas


def within(positions, side, reach, periodic):
    """[N, N] True where two particles lie closer than ``reach`` (brute force over all pairs)."""
    d = positions[:, None, :] - positions[None, :, :]
    if periodic:
        d -= side * np.round(d / side)
    r2 = np.sum(d**2, axis=-1)
    np.fill_diagonal(r2, np.inf)
    return r2 < reach**2


def listed(pair_list):
    """[N, N] True where the list holds the pair."""
    neighbours = np.asarray(pair_list.neighbours)
    n = len(neighbours)
    table = np.zeros((n, n + 1), bool)
    table[np.arange(n)[:, None], neighbours] = True
    return table[:, :n]


def screened_pairs(positions, side, periodic):
    # 8 cells of r_c + skin per side, a skin of r_c/10; room for the clump's fullest cell (~6x
    # the mean) and a few more
    pairs = ScreenedPairs((side,) * 3, split=side / 40, cutoff=side / 9, capacity=1, periodic=periodic,
                          skin=side / 90)
    return dataclasses.replace(pairs, capacity=pairs.occupancy(positions) + 8)


def moved(positions, displacement, side, periodic):
    positions = positions + displacement
    return np.mod(positions, side) if periodic else np.clip(positions, 0.0, side * (1 - 1e-12))


@pytest.mark.parametrize("periodic", [True, False], ids=["periodic", "walls"])
def test_pair_list_holds_every_pair_within_the_cutoff_until_it_is_rebuilt(periodic):
    positions, _, side = clustered_gas()
    pairs = screened_pairs(positions, side, periodic)
    pair_list = pairs.pair_list(positions)
    assert not bool(pair_list.overflow)
    # built: exactly the pairs within r_c + skin
    np.testing.assert_array_equal(listed(pair_list), within(positions, side, pairs.reach, periodic))
    assert int(pair_list.fullest) == int(np.max(np.sum(within(positions, side, pairs.reach, periodic), axis=1)))
    refreshed = jax.jit(pairs.refreshed)
    rng = np.random.default_rng(0)
    direction = rng.normal(size=positions.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    # every particle moved by up to 0.49 skin (just under skin/2): no rebuild, yet every pair
    # now closer than r_c is listed (two particles closing in gain at most the skin)
    drifted = moved(positions, direction * rng.uniform(0, 0.49 * pairs.skin, (len(positions), 1)), side, periodic)
    kept = refreshed(pair_list, drifted)
    np.testing.assert_array_equal(kept.reference, pair_list.reference)
    closer = within(drifted, side, pairs.cutoff, periodic)
    assert closer.sum() > 1000 and np.all(listed(kept)[closer])
    # one particle past skin/2: rebuilt at the new positions
    jumped = drifted.copy()
    jumped[0] = moved(jumped[0], np.array([0.51 * pairs.skin, 0.0, 0.0]), side, periodic)
    rebuilt = refreshed(pair_list, jumped)
    np.testing.assert_array_equal(rebuilt.reference, jumped)
    np.testing.assert_array_equal(listed(rebuilt), within(jumped, side, pairs.reach, periodic))
    assert not bool(rebuilt.overflow)


def test_a_list_without_room_raises_its_flag():
    positions, _, side = clustered_gas()
    pairs = screened_pairs(positions, side, True)
    most = int(np.max(np.sum(within(positions, side, pairs.reach, True), axis=1)))
    short = pairs.pair_list(positions, rows=most - 1)
    assert bool(short.overflow) and int(short.fullest) == most
    assert not bool(pairs.pair_list(positions, rows=most).overflow)
    # a cell fuller than the table's capacity at a rebuild: pairs could be missing, so flagged
    crowded = dataclasses.replace(pairs, capacity=pairs.occupancy(positions) - 1)
    assert bool(crowded.pair_list(positions).overflow)
    roomy = dataclasses.replace(pairs, capacity=pairs.occupancy(positions))
    pair_list = roomy.pair_list(positions)
    assert not bool(pair_list.overflow)
    # the clump squeezed towards its centre and rebuilt: its cells no longer hold it
    centre = 0.3 * side
    squeezed = np.where(np.linalg.norm(positions - centre, axis=1, keepdims=True) < 0.15 * side,
                        centre + 0.5 * (positions - centre), positions)
    assert bool(jax.jit(roomy.refreshed)(pair_list, squeezed).overflow)


def p3m_term(positions, charges, side, periodic, precision):
    structure, _ = for_tolerance(positions, charges, 1.0, box=side, tolerance=1e-3, periodic=periodic,
                                 precision=precision)
    skin = ScreenedPairs.largest_skin(structure.box, structure.cutoff, 0.1, periodic)
    return P3MTerm(dataclasses.replace(structure, skin=skin))


def pme_term(positions, charges, side, periodic, precision):
    # 4 cells a side: at N = 1000 PME picks 3, which leaves no room for a skin (r_c + skin <= L/3)
    structure = PME.for_positions(positions, side, cells=4)
    return PMETerm(dataclasses.replace(structure, skin=ScreenedPairs.largest_skin(structure.box, structure.cutoff, 0.1)))


@pytest.mark.parametrize("method, periodic, precision, rounding", [
    (p3m_term, True, "float64", 1e-13), (p3m_term, False, "float64", 1e-13), (p3m_term, True, "float32", 1e-5),
    (pme_term, True, "float64", 1e-13),
], ids=["p3m-periodic", "p3m-walls", "p3m-periodic-float32", "pme"])
def test_short_range_through_the_pair_list_gives_the_cell_sum(method, periodic, precision, rounding):
    positions, charges, side = clustered_gas()
    term = method(positions, charges, side, periodic, precision)
    term = term.with_capacity(term.structure.pairs.occupancy(positions))
    assert term.structure.skin > 0
    x, c = jnp.asarray(positions), jnp.asarray(charges)
    force, energy, overflow, _ = jax.jit(term)(x, c, -2.0)
    pair_list = jax.tree_util.tree_map(lambda leaf: leaf[0], term.initial_state(x[None]))
    listed_force, listed_energy, listed_overflow, _ = jax.jit(term)(x, c, -2.0, pair_list)
    assert not bool(overflow) and not bool(listed_overflow)
    # the same pairs summed in another order: rounding only (float32: ~1e-7 a pair, grown by
    # the cancellation of the clump's opposite charges)
    assert float(jnp.max(jnp.abs(listed_force - force)) / jnp.max(jnp.abs(force))) < rounding
    assert abs(float(listed_energy) / float(energy) - 1.0) < rounding


def test_p3m_run_with_a_pair_list_follows_the_run_without():
    """A periodic P3M run whose pair list starts without headroom (so a block overflows, is
    regrown and redone) and is rebuilt as the gas moves, against the same run through the cells:
    the forces agree to rounding (1e-16 relative), so after 800 steps the trajectories may only
    differ by rounding grown through a few collisions a particle."""
    scene = granjax.demo_scene().replace(
        particles={"number": 300},
        long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-2, "during_equilibration": True},
        integration={"equilibration": 0.0},
    )
    states = runner.initial_states(scene)
    integrator = runner.build(scene, states.position)
    term = integrator.force_fn.long_range
    assert term.structure.skin > 0
    cells_only = runner.build(scene.replace(long_range={"skin": 0.0}), states.position)
    assert cells_only.force_fn.long_range.structure.skin == 0.0
    params = runner.parameters(scene)
    contacts = integrator.search.allocate_ensemble(states.position, states.radius)
    # no headroom: the first rebuild that finds a fuller row overflows, and the block is redone
    pairs = term.structure.pairs
    rows = max(int(pairs.pair_list(x).fullest) for x in states.position)
    tight = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *[pairs.pair_list(x, rows) for x in states.position])
    run = dict(records=4, record_every=200, records_per_block=2)
    with_list = contacts.set(long_range=tight)
    end, neighbors, records = simulate(integrator, integrator.initialize(states, with_list, params), with_list,
                                       params, **run)
    end_cells, _, records_cells = simulate(cells_only, cells_only.initialize(states, contacts, params), contacts,
                                           params, **run)
    pair_list = neighbors.long_range
    assert pair_list.neighbours.shape[-1] > rows and not bool(jnp.any(pair_list.overflow))
    # rebuilt on the way: its reference is no longer the start
    assert bool(jnp.any(pair_list.reference != states.position))
    assert int(records.values["collisions"][0, -1]) > 10
    np.testing.assert_allclose(end.position, end_cells.position, rtol=0, atol=1e-9 * scene.particles.box_side)
    np.testing.assert_allclose(records.values["potential_energy"], records_cells.values["potential_energy"],
                               rtol=1e-9)
