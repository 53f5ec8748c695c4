"""Long-range forces as a term of the simulation: signs, energy, capacity growth, scene checks."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import granjax
from granjax import runner
from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.contact.neighbors import ContactSearch
from granjax.dynamics.integrator import VelocityVerlet
from granjax.dynamics.simulation import simulate
from granjax.forces.direct import DirectTerm
from granjax.forces.hlc import HLC
from granjax.forces.model import ForceModel, Parameters
from granjax.registry import MethodRefused
from granjax.scenes.scene import Scene
from granjax.state import ParticleState

MASS = 1.0472e-6
RADIUS = 5e-4


def two_body(strength, separation, speed, steps, dt=2e-5):
    boundary = Boundary("open", (0.05,) * 3)
    search = ContactSearch(boundary, cutoff=2 * RADIUS, skin=RADIUS, brute_force=True)
    integrator = VelocityVerlet(boundary, search, ForceModel(boundary, DirectTerm()), dt)
    position = jnp.array([[0.025 - separation / 2, 0.025, 0.025], [0.025 + separation / 2, 0.025, 0.025]])
    velocity = jnp.array([[speed, 0.0, 0.0], [-speed, 0.0, 0.0]])
    states = jax.tree_util.tree_map(lambda a: a[None], ParticleState.create(position, velocity, RADIUS, MASS))
    neighbors = search.allocate_ensemble(states.position, states.radius)
    params = jax.tree_util.tree_map(lambda a: a[None], Parameters(SpringDashpot.from_restitution(1.0, 1e-3), jnp.asarray(strength)))
    states = integrator.initialize(states, neighbors, params)

    def body(carry, _):
        s, n = integrator.step(*carry, params)
        return (s, n), (s.position[0, 1, 0] - s.position[0, 0, 0], s.potential_energy[0],
                        0.5 * MASS * jnp.sum(s.velocity[0] ** 2))

    _, (distance, potential, kinetic) = jax.lax.scan(body, (states, neighbors), None, length=steps)
    return np.asarray(distance), np.asarray(potential), np.asarray(kinetic)


def test_repulsion_turns_two_spheres_around_at_the_energy_barrier():
    """k < 0 repels: 1/2 m_red v^2 = |k| m^2 (1/r_min - 1/r_0), an independent closed form."""
    strength = -2e8 * 6.67e-11 * 0.5  # k = -c G with c = 1e8
    r0, speed = 0.008, 0.002
    distance, potential, kinetic = two_body(strength, r0, speed, 30000, dt=1e-4)  # no contact: dt free
    coupling = -strength * MASS**2
    kinetic0 = 0.5 * (MASS / 2) * (2 * speed) ** 2
    r_min = 1.0 / (kinetic0 / coupling + 1.0 / r0)
    assert r_min > 2 * RADIUS  # they never touch
    assert abs(distance.min() / r_min - 1) < 1e-6
    energy = kinetic + potential
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-8
    assert distance[-1] > distance.min()  # and fly apart again


def test_attraction_pulls_resting_spheres_together_in_the_free_fall_time():
    """k > 0 attracts: radial Kepler fall from rest, r(t) from the cycloid, checked at t_ff/2."""
    strength = 2e7 * 6.67e-11
    r0 = 0.01
    mu = strength * 2 * MASS  # G (m1 + m2)
    steps = 30000
    distance, potential, kinetic = two_body(strength, r0, 0.0, steps)
    time = 2e-5 * np.arange(1, steps + 1)
    # cycloid: r = r0 (1 + cos eta)/2, t = sqrt(r0^3 / (8 mu)) (eta + sin eta)
    eta = np.linspace(0, np.pi * 0.9, 2000)
    r_theory = r0 * (1 + np.cos(eta)) / 2
    t_theory = np.sqrt(r0**3 / (8 * mu)) * (eta + np.sin(eta))
    mask = distance > 0.3 * r0
    np.testing.assert_allclose(distance[mask], np.interp(time[mask], t_theory, r_theory), rtol=1e-6)
    assert potential[0] < 0  # attractive potential is negative (eq 2.1 convention)


@pytest.mark.parametrize("every", [1, 5])
def test_elastic_gas_with_long_range_forces_conserves_energy(every):
    """Also with the long-range force as outer kicks every 5 steps (t_c / 10), the scene's
    ``long_range.every``: r-RESPA is symplectic, its energy error bounded like velocity Verlet's."""
    scene = granjax.demo_scene().replace(
        particles={"number": 300}, contact={"restitution": 1.0},
        long_range={"method": "direct", "thesis_c": 2e8, "images": "shifted", "during_equilibration": True,
                    "every": every},
        integration={"duration": 0.05, "equilibration": 0.0, "record_every": 100, "records_per_block": 25},
    )
    records = granjax.run(scene)
    energy = records["kinetic_energy"][0] + records["elastic_energy"][0] + records["potential_energy"][0]
    assert records["potential_energy"][0, 0] > 0  # repulsive: positive potential energy
    # velocity Verlet, z = 50: bounded O(dt^2) error; measured 6e-6 over 5000 steps at N = 300
    assert np.max(np.abs(energy / energy[0] - 1)) < 2e-5
    assert np.max(np.abs(records["momentum"][0])) < 1e-18  # pair forces are antisymmetric
    with pytest.raises(ValueError, match="multiple of long_range.every = 3"):
        scene.replace(long_range={"every": 3})


def test_hlc_feeds_energy_into_a_strongly_repelling_gas():
    """HLC's cell-centred cover and pseudo particles change at once as a grain crosses a cell face:
    a grain sitting in its neighbours' potential wells is left above the new minima at every such
    jump, so a strongly repelling elastic gas gains energy (benchmarks/elastic_heating.py: T_g
    +3-8 % per Enskog time at x >= 9, N = 1000). Here x(0) = 8.8 (c_b = 1.2e10, nu = 0.076),
    N = 300, 5000 steps: HLC (m, H = 2) gains more than 1 % of the kinetic energy (measured 5.8 %;
    3.7 % and 12 % with seeds 1 and 7), while the minimum-image sum keeps it to velocity Verlet's
    2e-5 (the bound of the test above)."""
    gains = {}
    for name, long_range in {"hlc": {"method": "hlc", "levels": 2, "order": "m"},
                             "direct": {"method": "direct", "images": "shifted"}}.items():
        scene = granjax.demo_scene().replace(
            particles={"number": 300}, contact={"restitution": 1.0},
            long_range={**long_range, "thesis_c": 1.2e10, "during_equilibration": True, "every": 5},
            integration={"duration": 0.1, "equilibration": 0.0, "record_every": 100, "records_per_block": 25})
        records = granjax.run(scene)
        energy = records["kinetic_energy"][0] + records["elastic_energy"][0] + records["potential_energy"][0]
        gains[name] = (energy[-1] - energy[0]) / np.mean(records["kinetic_energy"][0])
    assert gains["hlc"] > 0.01
    assert abs(gains["direct"]) < 2e-5


def test_hlc_capacity_grows_and_the_run_matches_a_roomy_one():
    scene = granjax.demo_scene().replace(
        particles={"number": 150}, contact={"restitution": 0.9},
        long_range={"method": "hlc", "thesis_c": 2e8, "levels": 1},
        integration={"duration": 0.01, "equilibration": 0.0, "record_every": 50, "records_per_block": 10},
    )
    states = runner.initial_states(scene)
    integrator = runner.build(scene, states.position)
    neighbors = integrator.search.allocate_ensemble(states.position, states.radius)
    params = runner.parameters(scene)
    results = []
    for capacity in (4, 32):  # 32 holds the fullest of the 27 cells (mean 5.6 particles)
        model = ForceModel(integrator.boundary, integrator.force_fn.long_range.with_capacity(capacity))
        tight = dataclasses.replace(integrator, force_fn=model)
        start = tight.initialize(states, neighbors, params)  # overflows when tight: simulate regrows
        # the tight table really ran out of room (else this test would test nothing)
        assert bool(np.any(start.overflow)) == (capacity == 4)
        final, _, records = simulate(tight, start, neighbors, params, records=4, record_every=50, records_per_block=2)
        results.append((final, records))
    # equal up to the summation order of differently padded cell tables
    np.testing.assert_allclose(results[0][0].position, results[1][0].position, rtol=0, atol=1e-15)
    np.testing.assert_allclose(results[0][1]["potential_energy"], results[1][1]["potential_energy"], rtol=1e-10)


def test_scene_long_range_validation():
    # a refusal of valid settings by this scene is its own type, so that a sweep can skip the method
    with pytest.raises(MethodRefused, match=r"long_range.levels = 3 makes linked cells .* smaller than a particle diameter"):
        Scene.from_dict({"long_range": {"method": "hlc", "levels": 3}})
    with pytest.raises(ValueError, match="give strength or thesis_c, not both"):
        Scene.from_dict({"long_range": {"method": "direct", "strength": 1.0, "thesis_c": 2e7}})
    with pytest.raises(ValueError, match=r"long_range.method = 'pp'"):
        Scene.from_dict({"long_range": {"method": "pp"}})
    assert Scene.from_dict({"long_range": {"thesis_c": 2e7}}).long_range.coupling == pytest.approx(-2e7 * 6.67e-11)


def test_hlc_structure_rejects_background_without_periodicity():
    with pytest.raises(ValueError, match="background = True needs periodic = True"):
        HLC((1.0,) * 3, 2, False, capacity=4, background=True)


def test_pme_term_in_a_run_and_its_scene_check():
    scene = granjax.demo_scene().replace(
        particles={"number": 100}, contact={"restitution": 1.0},
        long_range={"method": "pme", "thesis_c": 2e8, "during_equilibration": True},
        integration={"duration": 0.01, "equilibration": 0.0, "record_every": 50, "records_per_block": 10},
    )
    records = granjax.run(scene)
    energy = records["kinetic_energy"][0] + records["elastic_energy"][0] + records["potential_energy"][0]
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-5  # PME forces are the gradient of its energy
    with pytest.raises(MethodRefused, match="'pme' needs boundary.kind = 'periodic'"):
        Scene.from_dict({"long_range": {"method": "pme"}, "boundary": {"kind": "walls"}})
