"""Ring scenes (thesis ch. 5): particles on Kepler orbits around a fixed central body, walls, flat HLC.

:class:`RingScene` holds what fixes a ring run; :func:`prepare_ring` turns it into an integrator,
initial states and parameters for :func:`granjax.simulation.simulate`, and :func:`run_ring` runs it
with the energy watchdog on, keeping position snapshots. The thesis values (:func:`thesis_ring`)
are those of SPEC section 5; the ones the thesis does not state are derived there and below.
"""

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import require_choice, require_in_range
from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.forces import strength_from_thesis
from granjax.forces.central import CentralBody
from granjax.forces.hlc import HLC
from granjax.forces.p3m import REACHABLE, for_run
from granjax.initial import keplerian_ring
from granjax.integrator import VelocityVerlet
from granjax.neighbors import ContactSearch
from granjax.simulation import (
    EnergyWatchdog,
    ForceModel,
    LongRange,
    Parameters,
    Progress,
    simulate,
)
from granjax.state import ParticleState
from granjax.timestep import advise_time_step, time_step_limits

THESIS_MASS = 5.899e-16            # m [kg]
THESIS_DIAMETER = 7.86e-4          # 2a [m]
THESIS_SPRING = 4.55e-17           # contact spring k [N/m]
THESIS_TIME_STEP = 0.08            # dt [s]
# Derived (SPEC section 5): eq 5.9 with z = 100 gives the thesis's 0.11 s and 6.06 s for contact
# with bodies of radius 0.001 and 0.02 only for G M_c = 1.14e-10 m^3/s^2; Fig 5.1 centres the
# ring at R_0 ~ 0.09 m; the initial optical depth is ~0.3 (Fig 5.13). Not stated at all, our
# choices: a box 0.27 m wide (the Gaussian ring to 6 widths) and 4.8 mm high, so that the H = 4
# cells (3.3 x 3.3 x 4.8 mm) are about cubic, as the flat HLC's expansions need, and the contact
# cell list (cells of cutoff + skin = 2 diameters) has the 3 layers jax-md needs (in a 4 mm box
# it falls back to all N^2 pairs: 1.5 s per rebuild instead of 75 ms at N = 4728; see
# RingScene.__post_init__); heights with a standard deviation of half a diameter.
THESIS_CENTRAL_PARAMETER = 1.14e-10
THESIS_RING_RADIUS = 0.09


@dataclass(frozen=True)
class RingScene:
    """A ring run. Lengths in m, times in s, masses in kg.

    Attributes:
      number: N ring particles (thesis 4728).
      particle_radius, particle_mass: a, m.
      central_parameter: G M_c [m^3/s^2]; central_radius: a_c.
      ring_radius: R_0, where tau peaks; optical_depth: the peak tau_0 of the Gaussian profile,
        which with N fixes its width (N pi a^2 = tau_0 2 pi R_0 sqrt(2 pi) w).
      thickness: standard deviation of the heights; dispersion: random velocity per component
        [m/s], ``None`` for Omega(R_0) * thickness (a vertically settled ring).
      box_side, box_height: the walled box (the body at its centre).
      restitution, contact_time: the contact law; time_step: dt.
      self_gravity: the thesis's c_e (k = -c_e G; 0 off, c_e < 0 attracts).
      long_range: "none", "direct" (all pairs), "hlc" (flat, 3^H x 3^H x 1 cells, walls) or
        "p3m" (the accuracy-controlled mesh method, relative RMS force error ``tolerance``).
      levels, order: HLC H and multipole order.
      long_range_every: K, steps between self-gravity kicks (impulse multiple time stepping,
        :mod:`granjax.integrator`); the outer step K dt should stay well below the contact time
        and the orbital period (``advise`` checks K dt <= contact_time / 4).
      equilibration: seconds of elastic evolution without self-gravity before the run (thesis
        ch. 7: start from a settled ring); time, step and collision count restart at zero after.
      contact_search: "cells" (jax-md cell list over the whole box; a rebuild costs ~60 ms for
        the thesis box on 2 CPU cores, mostly for empty cells) or "all_pairs" (N(N-1)/2 pairs:
        cheaper up to a few hundred particles).
      seed: PRNG seed of the initial state.
    """

    number: int = 4728
    particle_radius: float = 0.5 * THESIS_DIAMETER
    particle_mass: float = THESIS_MASS
    central_parameter: float = THESIS_CENTRAL_PARAMETER
    central_radius: float = 0.02
    ring_radius: float = THESIS_RING_RADIUS
    optical_depth: float = 0.3
    thickness: float = 0.5 * THESIS_DIAMETER
    dispersion: float | None = None
    box_side: float = 0.27
    box_height: float = 0.0048
    restitution: float = 0.9
    contact_time: float = math.pi * math.sqrt(0.5 * THESIS_MASS / THESIS_SPRING)
    time_step: float = THESIS_TIME_STEP
    self_gravity: float = 0.0
    long_range: str = "none"
    levels: int = 4
    order: str = "m+q"
    tolerance: float = 1e-3
    long_range_every: int = 1
    equilibration: float = 0.0
    contact_search: str = "cells"
    seed: int = 0

    def __post_init__(self):
        require_in_range("ring.number", self.number, 1)
        for name in ("particle_radius", "particle_mass", "ring_radius", "optical_depth", "box_side",
                     "box_height", "contact_time", "time_step"):
            require_in_range(f"ring.{name}", getattr(self, name), 0.0, low_open=True)
        require_in_range("ring.central_parameter", self.central_parameter, 0.0)
        require_in_range("ring.central_radius", self.central_radius, 0.0, 0.5 * self.ring_radius)
        require_in_range("ring.restitution", self.restitution, 0.0, 1.0, low_open=True)
        require_in_range("ring.self_gravity", self.self_gravity, high=0.0)
        require_choice("ring.long_range", self.long_range, {"none", "direct", "hlc", "p3m"})
        require_in_range("ring.tolerance", self.tolerance, REACHABLE, 1.0)
        require_choice("ring.order", self.order, {"m", "m+q", "exact"})
        require_choice("ring.contact_search", self.contact_search, {"cells", "all_pairs"})
        require_in_range("ring.levels", self.levels, 1, 6)
        require_in_range("ring.long_range_every", self.long_range_every, 1)
        require_in_range("ring.equilibration", self.equilibration, 0.0)
        outer = self.ring_radius + 6.0 * self.width
        require_in_range("ring.box_side", self.box_side, 2.0 * outer)
        require_in_range("ring.box_height", self.box_height, 2.0 * (3.0 * self.thickness + self.particle_radius))
        cell = self.box_side / 3**self.levels
        if self.long_range == "hlc" and self.box_height > 1.5 * cell:
            # a block much taller than wide is no multipole source for its lateral neighbours: at
            # height/width = 3.6 we measured 10-51 % RMS force error for m+q (0.5 % at 1.2)
            raise ValueError(
                f"ring.box_height = {self.box_height:g} m is too tall for flat HLC cells {cell:.3g} m wide "
                f"(levels = {self.levels}); allowed: box_height <= {1.5 * cell:.3g} m or fewer levels")

    @property
    def width(self):
        """Standard deviation w of the Gaussian tau(R) [m] from N and tau_0."""
        return self.number * self.particle_radius**2 / (2.0 * self.optical_depth * self.ring_radius * math.sqrt(2.0 * math.pi))

    @property
    def central(self):
        centre = (0.5 * self.box_side, 0.5 * self.box_side, 0.5 * self.box_height)
        return CentralBody(self.central_parameter, self.central_radius, centre)

    @property
    def kepler_period(self):
        """T_Kep at R_0 [s]."""
        return float(self.central.kepler_period(self.ring_radius))

    @property
    def strength(self):
        """k of eq 2.1 for the self-gravity [m^3 kg^-1 s^-2]."""
        return strength_from_thesis(self.self_gravity)

    @property
    def law(self):
        return SpringDashpot.from_restitution(self.restitution, self.contact_time)

    def advise(self):
        """Check the time step against contacts, self-gravity and the central body (eq 5.9), and
        the self-gravity's outer step K dt against a quarter contact and eq 5.9 at contact."""
        encounters = dict(particle_mass=self.particle_mass, radius=self.particle_radius, strength=self.strength)
        time_step = advise_time_step(
            self.contact_time, self.time_step, min_steps_per_contact=50, central=self.central,
            natural_frequency=float(self.law.natural_frequency), start_distance=self.ring_radius, **encounters)
        outer = self.long_range_every * self.time_step
        if self.long_range_every > 1 and self.strength:
            # the contact's spring must not resonate with the kicks (half period = t_c)
            limit = min(0.25 * self.contact_time, time_step_limits(self.contact_time, **encounters)["self_gravity"])
            if outer > limit * (1.0 + 1e-9):
                raise ValueError(
                    f"ring.long_range_every = {self.long_range_every} makes the self-gravity step "
                    f"{outer:g} s, longer than {limit:g} s (a quarter contact time and eq 5.9 at contact); "
                    f"allowed: long_range_every <= {max(1, int(limit / self.time_step))}")
        return time_step

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    def to_dict(self):
        """The scene as TOML-like sections (what the H5MD writer stores under /parameters)."""
        ring = {k: v for k, v in dataclasses.asdict(self).items() if v is not None}
        return {"ring": ring}

    @classmethod
    def from_dict(cls, data):
        """Scene from a ``[ring]`` table; unknown keys and wrong types raise ValueError naming them."""
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for key, value in data.items():
            if key not in fields:
                raise ValueError(f"unknown key ring.{key} = {value!r}; allowed keys in [ring]: {sorted(fields)}")
            default = fields[key].default
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            if (isinstance(default, bool) and not isinstance(value, bool)) or (
                    isinstance(default, str) and not isinstance(value, str)) or (
                    (default is None or isinstance(default, float)) and not numeric) or (
                    isinstance(default, int) and not isinstance(default, bool) and not isinstance(value, int)):
                raise ValueError(f"ring.{key} = {value!r} has the wrong type; expected {type(default).__name__}")
        return cls(**data)


def thesis_ring(**changes):
    """The ring of thesis ch. 5 (N = 4728, r = 0.9, walls, H = 4), with any field changed."""
    return RingScene(**changes)


class RingRun(NamedTuple):
    """What :func:`prepare_ring` builds: pass it to :func:`run_ring` or take it apart for simulate."""

    scene: RingScene
    integrator: VelocityVerlet
    states: ParticleState
    neighbors: object
    params: Parameters


def prepare_ring(scene, *, members=1, check_time_step=True, extra=None):
    """Integrator, initial states (``members`` seeds) and parameters of a ring scene.

    ``check_time_step=False`` skips :meth:`RingScene.advise` (to reproduce the failure of Fig 5.4
    on purpose); ``extra`` = (positions [K, 3], velocities [K, 3]) adds K particles to the ring.
    """
    if check_time_step:
        scene.advise()
    box = (scene.box_side, scene.box_side, scene.box_height)
    boundary = Boundary("walls", box)
    central = scene.central
    radius = jnp.full((scene.number,), scene.particle_radius)
    states = []
    for member in range(members):
        position, velocity = keplerian_ring(
            jax.random.PRNGKey(scene.seed + member), radius, central, boundary, ring_radius=scene.ring_radius,
            width=scene.width, thickness=scene.thickness,
            dispersion=scene.dispersion if scene.dispersion is not None else
            2.0 * math.pi / scene.kepler_period * scene.thickness,
        )
        if extra is not None:
            position = jnp.concatenate([position, jnp.asarray(extra[0], float)])
            velocity = jnp.concatenate([velocity, jnp.asarray(extra[1], float)])
        n = position.shape[0]
        states.append(ParticleState.create(position, velocity, scene.particle_radius * jnp.ones(n),
                                           scene.particle_mass * jnp.ones(n)))
    states = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *states)
    diameter = 2.0 * scene.particle_radius
    search = ContactSearch(boundary, cutoff=diameter, skin=diameter, brute_force=scene.contact_search == "all_pairs")
    forces = ForceModel(boundary, _long_range(scene, box, states.position), central,
                        long_range_every=scene.long_range_every)
    integrator = VelocityVerlet(boundary, search, forces, scene.time_step)
    params = Parameters(contact=scene.law, strength=jnp.asarray(scene.strength))
    params = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (members,) + jnp.shape(x)), params)
    neighbors = search.allocate_ensemble(states.position)
    if scene.equilibration > 0.0:
        elastic = params.set(contact=SpringDashpot.from_restitution(jnp.ones(members), scene.contact_time),
                             strength=jnp.zeros(members))
        every = forces.multiple_time_step
        steps = max(every, round(scene.equilibration / scene.time_step / every) * every)
        states, neighbors, _ = simulate(integrator, integrator.initialize(states, neighbors, elastic), neighbors,
                                        elastic, records=1, record_every=steps, records_per_block=1,
                                        watchdog=EnergyWatchdog())
        zero = jnp.zeros_like(states.time)
        states = states.set(time=zero, step=jnp.zeros_like(states.step), collisions=jnp.zeros_like(states.collisions))
    states = integrator.initialize(states, neighbors, params)
    return RingRun(scene, integrator, states, neighbors, params)


def _long_range(scene, box, positions):
    if scene.long_range == "none" or scene.self_gravity == 0.0:
        return None
    if scene.long_range == "direct":
        return LongRange("direct", images="open", box=box)
    if scene.long_range == "p3m":
        charges = np.full(scene.number, scene.particle_mass)
        return LongRange("p3m", structure=for_run(positions, charges, box=box, tolerance=scene.tolerance))
    structure = HLC(box, scene.levels, False, capacity=1, order=scene.order, flat=True)
    occupancy = max(int(structure.cell_table(x)[1]) for x in positions)
    return LongRange("hlc", structure=dataclasses.replace(structure, capacity=max(2, int(1.5 * occupancy) + 1)))


def run_ring(run, duration, *, record_every=100, snapshots=10, watchdog=EnergyWatchdog(), progress=None,
             output=None, resume=False):
    """Run a prepared ring for ``duration`` [s]; returns (Records from t = 0, snapshots, final RingRun).

    ``snapshots`` evenly spaced (time, positions [M, N, 3], velocities [M, N, 3]) are kept, the
    first at t = 0. The watchdog (None to switch it off) stops a run that gains energy. With an
    ``output`` path every block (records and its snapshot) is appended to an H5MD file and the
    run checkpointed to ``output + ".ckpt"`` as soon as the block is accepted, so a killed or
    stopped run leaves a readable file up to its last good block; ``resume=True`` continues it
    from there (same scene, duration and settings) to the numbers the uninterrupted run gives, and
    returns the whole run's records and snapshots read back from the file.
    """
    from granjax import __version__
    from granjax.io.checkpoint import restore_run, save_run
    from granjax.io.h5md import H5MDWriter, read_records, read_snapshots
    from granjax.simulation import Records

    steps = max(1, round(duration / run.integrator.time_step))
    records = max(snapshots, steps // record_every)
    records -= records % snapshots
    members, number = run.states.position.shape[:2]
    identity = json.dumps({"ring": run.scene.to_dict()["ring"], "members": members, "records": records,
                           "record_every": record_every, "snapshots": snapshots}, sort_keys=True)
    checkpoint = None if output is None else f"{output}.ckpt"
    kept = [(float(run.states.time[0]), np.asarray(run.states.position), np.asarray(run.states.velocity))]
    first = Records.from_states(run.states)
    writer, done = None, 0
    if resume:
        if output is None or not os.path.exists(checkpoint):
            raise FileNotFoundError(f"resume: no checkpoint {checkpoint!r} to resume from")
        states, neighbors, done, integrator = restore_run(checkpoint, run.integrator, identity)
        run = run._replace(integrator=integrator, states=states, neighbors=neighbors)
        writer = H5MDWriter.reopen(output, members=members, number=number)
        writer.truncate(int(states.step[0]))
    elif output is not None:
        writer = H5MDWriter(output, scene=run.scene, boundary=run.integrator.boundary, members=members,
                            number=number, version=__version__)
        writer.append_records(first)
        writer.append_snapshot(int(run.states.step[0]), *kept[0])
        save_run(checkpoint, run.states, run.neighbors, 0, identity, run.integrator)

    def keep(states, neighbors, block, integrator):
        nonlocal done
        done += len(block.time)
        kept.append((float(states.time[0]), np.asarray(states.position), np.asarray(states.velocity)))
        if writer is not None:
            writer.append_records(block)
            writer.append_snapshot(int(states.step[0]), *kept[-1])
            save_run(checkpoint, states, neighbors, done, identity, integrator)

    states, neighbors, recorded = simulate(
        run.integrator, run.states, run.neighbors, run.params, records=records - done, record_every=record_every,
        records_per_block=records // snapshots, progress=Progress(on_block=keep, bar=progress), watchdog=watchdog,
    )
    if resume:
        recorded, kept = read_records(output, number), read_snapshots(output)
    else:
        recorded = first.concatenate(recorded)
    return recorded, kept, run._replace(states=states, neighbors=neighbors)


def load_ring(path):
    """(RingScene, run settings) from a TOML file with a ``[ring]`` table and an optional ``[run]`` table
    (``orbits`` = duration in Kepler periods at R_0, default 1; ``record_every`` steps, default 100;
    ``snapshots``, default 10)."""
    import tomllib

    with open(path, "rb") as handle:
        data = tomllib.load(handle)
    unknown = set(data) - {"ring", "run"}
    if unknown:
        raise ValueError(f"unknown section {sorted(unknown)[0]!r} in a ring scene; allowed sections: ['ring', 'run']")
    settings = {"orbits": 1.0, "record_every": 100, "snapshots": 10}
    for key, value in data.get("run", {}).items():
        if key not in settings:
            raise ValueError(f"unknown key run.{key} = {value!r}; allowed keys in [run]: {sorted(settings)}")
        settings[key] = value
    require_in_range("run.orbits", settings["orbits"], 0.0, low_open=True)
    require_in_range("run.record_every", settings["record_every"], 1)
    require_in_range("run.snapshots", settings["snapshots"], 1)
    return RingScene.from_dict(data.get("ring", {})), settings


def ring_summary(scene, records, snapshots):
    """Short human-readable summary of a ring run: energy, virial ratio, temperatures, width."""
    from granjax.rings import observables

    central = scene.central
    (_, p0, v0), (_, p1, v1) = snapshots[0], snapshots[-1]
    total = records["kinetic_energy"][0] + records["external_energy"][0] + records["potential_energy"][0]
    potential = records["external_energy"][0] + records["potential_energy"][0]
    return "\n".join([
        f"ring: N = {scene.number}, R_0 = {scene.ring_radius:g} m, r = {scene.restitution}, c_e = {scene.self_gravity:g} "
        f"({scene.long_range}), {int(records.step[-1])} steps of {scene.time_step:g} s = "
        f"{records.time[-1] / scene.kepler_period:.3g} T_Kep; collisions {int(records['collisions'][0, -1])}",
        f"E_tot(t)/E_tot(0) = {total[-1] / total[0]:.6f}; virial ratio -<E_kin>/<E_pot> = "
        f"{float(observables.virial_ratio(records['kinetic_energy'][0], potential)):.4f} (eq 5.4: 0.5)",
        f"T_g (eq 5.2): {observables.ring_temperature(v0[0]):.3e} -> {observables.ring_temperature(v1[0]):.3e}; "
        f"dispersion about Kepler flow: {observables.kepler_dispersion(p0[0], v0[0], central):.3e} -> "
        f"{observables.kepler_dispersion(p1[0], v1[0], central):.3e} m^2/s^2",
        f"radial variance: {observables.radial_moments(p0[0], central)[2]:.3e} -> "
        f"{observables.radial_moments(p1[0], central)[2]:.3e} m^2",
    ])


__all__ = ["RingRun", "RingScene", "load_ring", "prepare_ring", "ring_summary", "run_ring", "thesis_ring"]
