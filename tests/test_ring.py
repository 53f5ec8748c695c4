"""Rings around a central body (thesis ch. 5): orbits, advisor, watchdog, set-up and observables."""

import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import granjax
from granjax import rings
from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.contact.neighbors import ContactSearch
from granjax.dynamics.integrator import VelocityVerlet
from granjax.dynamics.simulation import EnergyRunaway, simulate
from granjax.dynamics.timestep import (
    advise_time_step,
    central_closest_approach,
    encounter_time,
)
from granjax.forces.central import CentralBody
from granjax.forces.model import ForceModel, Parameters
from granjax.initial import keplerian_ring
from granjax.state import ParticleState

THESIS = rings.thesis_ring()
SCENES = pathlib.Path(granjax.__file__).parent / "scenes"


def one_orbiter(central, distance, time_step, speed_factor=1.0):
    """A single particle on a circular (or, with speed_factor != 1, eccentric) orbit in the body's plane."""
    box = (2.0 * central.centre[0],) * 2 + (2.0 * central.centre[2],)
    boundary = Boundary("walls", box)
    position = jnp.asarray(central.centre)[None] + jnp.array([[distance, 0.0, 0.0]])
    velocity = jnp.array([[0.0, speed_factor * float(central.kepler_speed(distance)), 0.0]])
    state = ParticleState.create(position, velocity, 1e-4, 1e-15)
    search = ContactSearch(boundary, cutoff=2e-4, skin=1e-4, brute_force=True)
    integrator = VelocityVerlet(boundary, search, ForceModel(boundary, None, central), time_step)
    states = jax.tree_util.tree_map(lambda x: x[None], state)
    neighbors = search.allocate_ensemble(states.position, states.radius)
    params = Parameters(SpringDashpot.from_restitution(jnp.ones(1), jnp.ones(1)), jnp.zeros(1))
    return integrator, integrator.initialize(states, neighbors, params), neighbors, params


def test_circular_orbit_keeps_keplers_period_and_its_energy():
    """100 orbits at R_0 around the thesis body, 4000 steps per orbit (velocity Verlet's phase
    error for a circular orbit is (Omega dt)^2/24 ~ 1e-7 per unit phase, its energy error is a
    bounded O((Omega dt)^2) wobble)."""
    central = THESIS.central
    period = float(central.kepler_period(THESIS.ring_radius))
    steps_per_orbit = 4000
    integrator, states, neighbors, params = one_orbiter(central, THESIS.ring_radius, period / steps_per_orbit)
    states, _, records = simulate(integrator, states, neighbors, params, records=100 * 40, record_every=100,
                                  records_per_block=4000)
    # the phase advances by 2 pi per period: fit it against time over the 100 orbits
    angles = []
    energy = records["kinetic_energy"][0] + records["external_energy"][0]
    # positions are not recorded; the phase follows from the momentum direction of the circular orbit
    momentum = records["momentum"][0]
    angles = np.unwrap(np.arctan2(momentum[:, 1], momentum[:, 0]))
    omega = np.polyfit(records.time, angles, 1)[0]
    assert abs(2.0 * np.pi / omega / period - 1.0) < 1e-6
    scale = abs(energy[0])
    assert np.max(np.abs(energy - energy[0])) / scale < 1e-7
    # no secular drift: the last ten orbits wobble about the same energy as the first ten
    assert abs(np.mean(energy[-400:]) - np.mean(energy[:400])) / scale < 1e-9


def test_encounter_time_reproduces_the_thesis_time_steps():
    """Eq 5.9 with z = 100: 0.11 s and 6.06 s for contact with bodies of radius 0.001 and 0.02
    (sec 5.2.2), from G M_c = 1.14e-10 (the value those two numbers imply)."""
    a = THESIS.particle_radius
    for central_radius, expected in [(0.001, 0.11), (0.02, 6.06)]:
        dt = encounter_time(THESIS.central_parameter, 1.0, a + central_radius) / 100
        assert dt == pytest.approx(expected, rel=0.02)


def test_advisor_refuses_the_fig_5_4_scene_and_accepts_the_thesis_ring():
    small = THESIS.replace(central_radius=0.001, self_gravity=-2e8)
    law = small.law
    assert central_closest_approach(small.central, float(law.natural_frequency), small.particle_radius,
                                    small.ring_radius) == 0.0
    with pytest.raises(ValueError, match="Fig 5.4"):
        small.advise()
    assert THESIS.replace(self_gravity=-2e8).advise() == pytest.approx(0.08)
    with pytest.raises(ValueError, match="time_step = 0.2"):
        advise_time_step(1.0, 0.2, particle_mass=1e-15, radius=1e-4, strength=1e-5)


def test_watchdog_stops_the_plunge_of_fig_5_4_and_lets_the_large_body_run():
    """A particle dropped from R_0/3 with 5 % of the circular speed falls onto the body. With
    a_c = 0.001 the soft contact cannot hold it, it reaches the point mass and the energy jumps:
    the watchdog stops the run. With a_c = 0.02 it bounces and the run goes on."""
    def plunge(central_radius):
        scene = THESIS.replace(number=30, optical_depth=0.01, central_radius=central_radius, self_gravity=-2e8,
                               long_range="direct", contact_search="all_pairs")
        centre = np.asarray(scene.central.centre)
        drop = scene.ring_radius / 3.0
        start = centre + np.array([0.0, -drop, 0.0])
        speed = 0.05 * float(scene.central.kepler_speed(drop))
        run = rings.prepare_ring(scene, check_time_step=False, extra=(start[None], np.array([[speed, 0.0, 0.0]])))
        fall = 0.5 * np.pi * np.sqrt(drop**3 / (2.0 * scene.central_parameter))
        return rings.run_ring(run, 1.3 * fall, record_every=50, snapshots=10)

    with pytest.raises(EnergyRunaway, match="eq 5.9"):
        plunge(0.001)
    records, snapshots, _ = plunge(0.02)
    distance = np.linalg.norm(snapshots[-1][1][0, -1] - np.asarray(THESIS.central.centre))
    assert distance > 0.02  # it bounced off the surface


def test_ring_observables_on_constructed_rings():
    central = CentralBody(1.0, 0.1, (2.5, 2.5, 0.5))
    boundary = Boundary("walls", (5.0, 5.0, 1.0))
    n = 1000
    radius = jnp.full(n, 0.01)
    width, sigma = 0.05, 0.01
    position, velocity = keplerian_ring(jax.random.PRNGKey(0), radius, central, boundary, ring_radius=2.0,
                                        width=width, thickness=0.05, dispersion=0.0)
    # a cold ring: no dispersion about the Kepler flow, but eq 5.2 sees the shear across its width,
    # T ~ Var(v_K(R))/3 with dv_K/dR = -v_K/(2R)
    assert rings.kepler_dispersion(position, velocity, central) < 1e-20
    shear = (0.5 * float(central.kepler_speed(2.0)) / 2.0 * width) ** 2 / 3.0
    assert rings.ring_temperature(velocity) == pytest.approx(shear, rel=0.1)
    # tau integrates to the particles' cross-section; the moments are the profile's
    edges = np.linspace(1.5, 2.5, 201)
    tau = rings.optical_depth(position, 0.01, central, edges)
    area = np.pi * np.diff(edges**2)
    assert np.sum(tau * area) == pytest.approx(n * np.pi * 1e-4, rel=1e-12)
    mu1, _, variance = rings.radial_moments(position, central)
    # sampled from R tau(R): mean R_0 + w^2/R_0, variance w^2 (1 - w^2/R_0^2) to first order; 1000 draws
    assert mu1 == pytest.approx(2.0 + width**2 / 2.0, abs=3 * width / np.sqrt(n))
    assert variance == pytest.approx(width**2, rel=3 * np.sqrt(2.0 / n))
    # a warm ring: the dispersion about the Kepler flow is the one put in
    warm_position, warm = keplerian_ring(jax.random.PRNGKey(1), radius, central, boundary, ring_radius=2.0,
                                         width=width, thickness=0.05, dispersion=sigma)
    assert rings.kepler_dispersion(warm_position, warm, central) == pytest.approx(sigma**2, rel=3 * np.sqrt(2.0 / (3 * n)))
    v_phi, counts = rings.azimuthal_velocity(position, velocity, central, edges)
    filled = counts > 0
    centres = 0.5 * (edges[1:] + edges[:-1])
    np.testing.assert_allclose(v_phi[filled], central.kepler_speed(centres[filled]), rtol=0.02)


def test_non_gravitating_ring_keeps_the_virial_ratio():
    """-E_kin/E_pot of one Kepler orbit lies in 0.5 -+ e/2 (vis-viva: 1 - r/2a), so the ring's ratio
    stays within half the largest eccentricity; averaged over an orbit it is 0.5 (eq 5.4) up to
    the energy the collisions remove. 100 particles, softened contacts (t_c = 160 s) for speed."""
    scene = THESIS.replace(number=100, optical_depth=0.03, contact_time=160.0, time_step=1.6, contact_search="all_pairs")
    run = rings.prepare_ring(scene)
    offset = np.asarray(run.states.position[0]) - np.asarray(scene.central.centre)
    velocity = np.asarray(run.states.velocity[0])
    r = np.linalg.norm(offset, axis=1)
    semi_major = 1.0 / (2.0 / r - np.sum(velocity**2, 1) / scene.central_parameter)
    h = np.cross(offset, velocity)
    eccentricity = np.sqrt(1.0 - np.sum(h**2, 1) / (scene.central_parameter * semi_major))
    records, _, _ = rings.run_ring(run, scene.kepler_period, record_every=100, snapshots=2)
    ratio = -records["kinetic_energy"][0] / records["external_energy"][0]
    assert np.all(np.abs(ratio - 0.5) <= 0.5 * eccentricity.max())
    dissipated = 1.0 - (records["kinetic_energy"][0, -1] + records["external_energy"][0, -1]) / (
        records["kinetic_energy"][0, 0] + records["external_energy"][0, 0])
    average = rings.virial_ratio(records["kinetic_energy"][0], records["external_energy"][0])
    # each orbit averages to 0.5 over its own period; over the common window T_Kep(R_0) it misses by at most
    # (e/2) |T_i - T|/T, and |T_i - T|/T = 1.5 |R_i - R_0|/R_0 < 0.1 across this ring
    assert abs(average - 0.5) < 0.5 * eccentricity.max() * 0.1 + abs(dissipated)


def test_moonlets_and_a_tabulated_profile():
    a = 0.01
    line = np.array([[2.0 * a * k, 0.0, 0.0] for k in range(5)])  # five touching grains
    triangle = np.array([[1.0, 1.0, 0.0], [1.0 + 2 * a, 1.0, 0.0], [1.0 + a, 1.0 + np.sqrt(3) * a, 0.0]])
    loners = np.array([[0.5, 0.5, 0.5], [0.7, 0.2, 0.1]])
    assert rings.moonlets(np.concatenate([line, triangle, loners]) + 2.0, a).tolist() == [5, 3]
    central = CentralBody(1.0, 0.1, (2.5, 2.5, 0.5))
    boundary = Boundary("walls", (5.0, 5.0, 1.0))
    grid = np.linspace(1.5, 2.5, 101)
    top_hat = np.where(np.abs(grid - 2.0) < 0.2, 1.0, 0.0)
    position, _ = keplerian_ring(jax.random.PRNGKey(4), jnp.full(500, 1e-3), central, boundary, ring_radius=2.0,
                                 width=0.1, thickness=0.0, dispersion=0.0, profile=(grid, top_hat))
    distance = np.hypot(*(np.asarray(position)[:, :2] - 2.5).T)
    assert distance.min() > 1.8 - 0.01 and distance.max() < 2.2 + 0.01  # the grid's linear interpolation
    # equal areas hold equal counts for a flat tau: the median R splits the annulus area in two; its
    # standard error is 1/(2 f sqrt(n)) = 0.013 for the 250 independent (mirrored) draws, f = 2R/(2.2^2 - 1.8^2)
    assert np.median(distance) == pytest.approx(np.sqrt((1.8**2 + 2.2**2) / 2), abs=4 * 0.013)
    # mirror pairs put the centre of mass on the body
    np.testing.assert_allclose(np.mean(np.asarray(position), axis=0), central.centre, atol=1e-12)


def test_ring_cli_writes_h5md_and_rejects_bad_keys(tmp_path):
    import h5py

    from granjax import cli

    scene = tmp_path / "ring.toml"
    scene.write_text('[ring]\nnumber = 40\noptical_depth = 0.02\ncontact_time = 80.0\ntime_step = 0.8\n'
                     'contact_search = "all_pairs"\n[run]\norbits = 0.02\nrecord_every = 20\nsnapshots = 2\n')
    assert cli.main(["ring", str(scene), "--no-progress"]) == 0
    with h5py.File(tmp_path / "ring.h5", "r") as f:
        energy = f["observables/external_energy/value"][:]
        assert f["particles/all/position/value"].shape == (3, 40, 3)  # t = 0 and two snapshots
        assert f["parameters/particles"].attrs["number"] == 40  # a ring is a scene: one file layout
    # 0.02 T_Kep = 397 steps -> 19 records of 20 steps, rounded down to a multiple of the 2 snapshots, plus t = 0
    assert len(energy) == 1 + 18 and np.all(energy < 0)
    bad = tmp_path / "bad.toml"
    bad.write_text("[ring]\nnumbr = 40\n")
    assert cli.main(["ring", str(bad)]) == 2
    bad.write_text("[ring]\ncentral_radius = 0.001\nself_gravity = -2e8\n")
    assert cli.main(["ring", str(bad)]) == 2  # the advisor refuses the Fig 5.4 scene


def test_equilibration_phase_restarts_the_clock_and_warns_on_tall_flat_cells():
    scene = THESIS.replace(number=30, optical_depth=0.01, contact_time=80.0, time_step=0.8,
                           contact_search="all_pairs", equilibration=400 * 0.8)
    run = rings.prepare_ring(scene)
    fresh = rings.prepare_ring(scene.replace(equilibration=0.0))
    assert int(run.states.step[0]) == 0 and float(run.states.time[0]) == 0.0
    assert not np.allclose(run.states.position, fresh.states.position)  # it did move the ring
    # elastic and without self-gravity, the phase keeps the orbital energy (Verlet's wobble only)
    energy = lambda r: float(r.states.external_energy[0] + 0.5 * np.sum(scene.particle_mass * r.states.velocity[0] ** 2))
    assert energy(run) == pytest.approx(energy(fresh), rel=1e-6)
    from granjax.forces.hlc import HLC

    with pytest.warns(UserWarning, match="taller than wide"):
        HLC((0.27, 0.27, 0.012), 4, False, capacity=1, flat=True)


class _Interrupt:
    """A progress bar that kills the run after ``blocks`` accepted blocks (as a SIGINT would)."""

    def __init__(self, blocks):
        self.blocks = blocks

    def update(self, _):
        self.blocks -= 1
        if self.blocks == 0:
            raise KeyboardInterrupt

    def set_postfix(self, **_):
        pass


def test_killed_gravitating_ring_resumes_to_the_same_numbers(tmp_path):
    """Checkpoint after every block: a run killed after 2 of 4 blocks and resumed ends bit for bit
    where the uninterrupted run ends, with the same records and snapshots in its file. Self-gravity
    acts through outer kicks every 4 steps, so the carried opening kick must survive the restart."""
    scene = THESIS.replace(number=40, optical_depth=0.02, contact_time=80.0, time_step=0.8, contact_search="all_pairs",
                           self_gravity=-2e8, long_range="direct", long_range_every=4)
    duration = 320 * scene.time_step
    whole, snaps, final = rings.run_ring(rings.prepare_ring(scene), duration, record_every=20, snapshots=4,
                                         output=tmp_path / "whole.h5")
    with pytest.raises(KeyboardInterrupt):
        rings.run_ring(rings.prepare_ring(scene), duration, record_every=20, snapshots=4,
                       output=tmp_path / "cut.h5", progress=_Interrupt(2))
    records, kept, resumed = rings.run_ring(rings.prepare_ring(scene), duration, record_every=20, snapshots=4,
                                            output=tmp_path / "cut.h5", resume=True)
    np.testing.assert_array_equal(resumed.states.position, final.states.position)
    np.testing.assert_array_equal(resumed.states.velocity, final.states.velocity)
    np.testing.assert_array_equal(records.step, whole.step)
    np.testing.assert_array_equal(records["potential_energy"], whole["potential_energy"])
    assert len(kept) == len(snaps) == 5
    np.testing.assert_array_equal(kept[-1][1], snaps[-1][1])
    assert np.all(whole["potential_energy"] < 0)  # self-gravity was on
    with pytest.raises(ValueError, match="different scene"):
        rings.run_ring(rings.prepare_ring(scene.replace(restitution=0.5)), duration, record_every=20, snapshots=4,
                       output=tmp_path / "cut.h5", resume=True)


def test_a_ring_is_a_scene_and_old_ring_files_load_as_that_scene(tmp_path):
    """The shipped ring scene (scene layout) and the same ring in the flat [ring] + [run] layout of
    earlier versions give one Scene; a ring needs its body, and [ring] keys need the placement."""
    from granjax.scenes.files import load_scene
    from granjax.scenes.scene import Scene

    legacy = tmp_path / "legacy.toml"
    legacy.write_text('[ring]\nnumber = 300\noptical_depth = 0.1\nrestitution = 0.9\ncontact_time = 80.0\n'
                      'time_step = 0.8\ncentral_radius = 0.02\nself_gravity = -2e5\nlong_range = "direct"\n'
                      'contact_search = "all_pairs"\n[run]\norbits = 0.1\nrecord_every = 100\nsnapshots = 5\n')
    old, new = load_scene(legacy).to_dict(), load_scene(SCENES / "ring.toml").to_dict()
    # 0.1 T_Kep = 1986 steps -> 19 records of 100, rounded down to a multiple of the 5 snapshots
    assert old["integration"].pop("duration") == pytest.approx(new["integration"].pop("duration"), rel=1e-12)
    assert old == new
    with pytest.raises(ValueError, match="needs a central body"):
        Scene.from_dict({"particles": {"placement": "kepler_ring"}, "boundary": {"kind": "walls"}})
    with pytest.raises(ValueError, match="ring.optical_depth is set but particles.placement = 'random'"):
        Scene.from_dict({"ring": {"optical_depth": 0.2}})
    with pytest.raises(ValueError, match="too narrow for the ring"):
        load_scene(SCENES / "ring.toml").replace(boundary={"box": [0.1, 0.1, 0.0048]})
