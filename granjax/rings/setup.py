"""Ring runs (thesis ch. 5): particles on Kepler orbits around a fixed central body, walls, flat HLC.

:class:`~granjax.rings.scene.RingScene` holds what fixes a ring run; :func:`prepare_ring` turns it into an integrator,
initial states and parameters for :func:`granjax.simulation.simulate`, and :func:`run_ring` runs it
with the energy watchdog on, keeping position snapshots. The thesis values (:func:`thesis_ring`)
are those of SPEC section 5; the ones the thesis does not state are derived there and below.
"""

import dataclasses
import json
import math
import os
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.forces.hlc import HLC
from granjax.forces.p3m import for_run
from granjax.initial import keplerian_ring
from granjax.integrator import VelocityVerlet
from granjax.neighbors import ContactSearch
from granjax.rings.scene import RingScene, load_ring, thesis_ring
from granjax.sharding import spread_members
from granjax.simulation import (
    EnergyWatchdog,
    ForceModel,
    LongRange,
    Parameters,
    Progress,
    simulate,
)
from granjax.state import ParticleState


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
    neighbors = search.allocate_ensemble(states.position, states.radius)
    states, neighbors, params = spread_members((states, neighbors, params), members)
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
        states, neighbors = spread_members((states, neighbors), members)
        run = run._replace(integrator=integrator, states=states, neighbors=neighbors)
        writer = H5MDWriter.reopen(output, members=members, number=number)
        writer.truncate(int(states.step[0]))
    elif output is not None:
        writer = H5MDWriter(output, scene=run.scene, boundary=run.integrator.boundary, members=members,
                            number=number, version=__version__, radius=run.states.radius)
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
