"""From a :class:`~granjax.scene.Scene` to records and an H5MD file: the driver behind the CLI.

``run(scene)`` places the particles, equilibrates elastically (thesis ch 4, footnote 4), then
switches dissipation on, resets time and the collision count to zero and records the
production phase. With an output path it writes H5MD and a checkpoint after every block;
``resume=True`` continues from that checkpoint to the same numbers, bit for bit.
"""

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from granjax import initial
from granjax.boundary import Boundary
from granjax.contact import SpringDashpot
from granjax.forces.hlc import HLC, choose_levels
from granjax.forces.p3m import for_run
from granjax.integrator import VelocityVerlet
from granjax.io.checkpoint import restore_run, save_run
from granjax.io.h5md import H5MDWriter, read_records
from granjax.neighbors import ContactSearch
from granjax.sharding import spread_members
from granjax.simulation import (
    ForceModel,
    LongRange,
    Parameters,
    Progress,
    Records,
    simulate,
)
from granjax.state import ParticleState
from granjax.timestep import advise_time_step


def build(scene, positions=None):
    """Static pieces of a scene: (boundary, integrator).

    ``positions`` [M, N, 3] size the HLC cell capacity (1.5x the fullest cell); without them a
    capacity of 4x the mean occupancy is allocated (it grows on overflow either way).
    """
    p = scene.particles
    boundary = Boundary(scene.boundary.kind, (p.box_side,) * 3)
    diameter = 2.0 * p.radius
    search = ContactSearch(boundary, cutoff=diameter, skin=scene.integration.skin * diameter)
    time_step = advise_time_step(scene.contact.contact_time, scene.time_step)
    forces = ForceModel(boundary, long_range_term(scene, boundary, positions), long_range_every=scene.long_range.every)
    return boundary, VelocityVerlet(boundary, search, forces, time_step)


def long_range_term(scene, boundary, positions=None):
    """The :class:`LongRange` term a scene asks for, or None."""
    lr = scene.long_range
    if lr.method == "none":
        return None
    periodic = boundary.kind == "periodic"
    if lr.method == "direct":
        return LongRange("direct", images=lr.images if periodic else "open", box=boundary.box)
    if lr.method == "pme":
        return LongRange("pme", box=boundary.box)
    if lr.method == "p3m":
        if positions is None:
            raise ValueError("long_range.method = 'p3m' chooses its mesh from the initial positions: pass them")
        charges = np.full(scene.particles.number, scene.particles.mass)
        structure = for_run(positions, charges, box=boundary.box, tolerance=lr.tolerance, periodic=periodic)
        return LongRange("p3m", structure=structure)
    levels = lr.levels or choose_levels(scene.particles.number)
    while levels > 1 and min(boundary.box) / 3**levels < 2.0 * scene.particles.radius:
        levels -= 1  # automatic choice: never cells narrower than a particle
    structure = HLC(boundary.box, levels, periodic, capacity=1, order=lr.order, near_field=lr.near_field,
                    cover=lr.cover, background=lr.background and periodic)
    if positions is None:
        capacity = max(4, int(4 * scene.particles.number / np.prod(structure.cells)))
    else:
        occupancy = max(int(structure.cell_table(jnp.asarray(x))[1]) for x in positions)
        capacity = max(2, int(1.5 * occupancy) + 1)
    return LongRange("hlc", structure=dataclasses.replace(structure, capacity=capacity))


def initial_states(scene, boundary):
    """Stacked states of all ensemble members (member k drawn from seed + k)."""
    p = scene.particles
    states = []
    for member in range(scene.ensemble.members):
        position_key, velocity_key = jax.random.split(jax.random.PRNGKey(p.seed + member))
        radius = jnp.full((p.number,), p.radius)
        mass = jnp.full((p.number,), p.mass)
        position = initial.placement(p.placement, position_key, radius, boundary)
        velocity = initial.maxwellian_velocities(velocity_key, mass, p.temperature)
        states.append(ParticleState.create(position, velocity, radius, mass))
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *states)


def parameters(scene, restitution=None, long_range=True):
    """Per-member :class:`Parameters` (leading axis M) for the scene, or another restitution.

    ``long_range=False`` sets the strength to zero (the elastic equilibration of ch. 4).
    """
    c = scene.contact
    law = SpringDashpot.from_restitution(
        c.restitution if restitution is None else restitution, c.contact_time, clamp_calibrated=c.clamp_calibrated
    )
    strength = scene.long_range.coupling if long_range else 0.0
    params = Parameters(contact=law, strength=jnp.asarray(strength, dtype=float))
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (scene.ensemble.members,) + jnp.shape(x)), params)


def run(scene, output=None, *, resume=False, progress=False):
    """Run ``scene``; returns the production :class:`~granjax.simulation.Records` from t = 0.

    Args:
      scene: a validated :class:`Scene`.
      output: H5MD path, or None to keep records in memory only.
      resume: continue from ``output + ".ckpt"``; the scene must be the same except for
        ``integration.duration``, so a finished run can also be extended.
      progress: show a progress bar with ETA and the current temperature.
    """
    from granjax import __version__

    boundary = Boundary(scene.boundary.kind, (scene.particles.box_side,) * 3)
    states = None if resume else initial_states(scene, boundary)
    _, integrator = build(scene, None if states is None else states.position)
    dt = integrator.time_step
    record_every = scene.integration.record_every
    total_records = max(1, round(scene.integration.duration / dt / record_every))
    params = parameters(scene)
    checkpoint = None if output is None else f"{output}.ckpt"
    scene_json = _identity(scene)

    if resume:
        if output is None or not os.path.exists(checkpoint):
            raise FileNotFoundError(f"resume: no checkpoint {checkpoint!r} to resume from")
        states, neighbors, done, integrator = restore_run(checkpoint, integrator, scene_json)
        states, neighbors = spread_members((states, neighbors), scene.ensemble.members)
        writer = H5MDWriter.reopen(output, members=scene.ensemble.members, number=scene.particles.number)
        writer.truncate(int(states.step[0]))
    else:
        neighbors = integrator.search.allocate_ensemble(states.position, states.radius)
        states, neighbors = spread_members((states, neighbors), scene.ensemble.members)
        states, neighbors = _equilibrate(scene, integrator, states, neighbors)
        states = integrator.initialize(states, neighbors, params)
        done = 0
        writer = None
        if output is not None:
            writer = H5MDWriter(output, scene=scene, boundary=boundary, members=scene.ensemble.members,
                                number=scene.particles.number, version=__version__, radius=states.radius)
            writer.append_records(Records.from_states(states))
            writer.append_snapshot(0, 0.0, states.position, states.velocity)
            save_run(checkpoint, states, neighbors, 0, scene_json, integrator)

    last_snapshot = done

    def on_block(states, neighbors, block, integrator):
        nonlocal done, last_snapshot
        done += len(block.time)
        if writer is None:
            return
        writer.append_records(block)
        every = scene.output.snapshot_every
        if every and done - last_snapshot >= every:
            writer.append_snapshot(int(states.step[0]), float(states.time[0]), states.position, states.velocity)
            last_snapshot = done
        save_run(checkpoint, states, neighbors, done, scene_json, integrator)

    first = Records.from_states(states) if not resume else None
    bar = tqdm(total=(total_records - done) * record_every, unit="step", disable=not progress, dynamic_ncols=True)
    with bar:
        states, neighbors, records = simulate(
            integrator, states, neighbors, params, records=total_records - done, record_every=record_every,
            records_per_block=scene.integration.records_per_block, progress=Progress(on_block=on_block, bar=bar),
        )
    if output is not None:
        return read_records(output, scene.particles.number)
    return first.concatenate(records) if records is not None else first


def _equilibrate(scene, integrator, states, neighbors):
    """Elastic phase (r = 1) of ``scene.integration.equilibration`` seconds; counters reset after."""
    steps = round(scene.integration.equilibration / integrator.time_step)
    elastic = parameters(scene, restitution=1.0, long_range=scene.long_range.during_equilibration)
    states = integrator.initialize(states, neighbors, elastic)
    if steps > 0:
        every = integrator.force_fn.multiple_time_step
        per_record = max(every, min(steps, 1000) // every * every)
        states, neighbors, _ = simulate(
            integrator, states, neighbors, elastic, records=max(1, steps // per_record), record_every=per_record,
            records_per_block=50,
        )
    zero = jnp.zeros_like(states.time)
    return states.set(time=zero, step=jnp.zeros_like(states.step), collisions=jnp.zeros_like(states.collisions)), neighbors


def _identity(scene):
    """What a checkpoint must match to be resumed: the scene less its duration (a resume may extend)."""
    data = scene.to_dict()
    data["integration"] = {k: v for k, v in data["integration"].items() if k != "duration"}
    return json.dumps(data, sort_keys=True)


def summary(scene, records):
    """Short human-readable summary of a finished run, with the Enskog/Haff comparison."""
    from granjax import theory

    p = scene.particles
    e = records.mean("kinetic_energy")
    t = records.time
    f0 = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, records.mean("temperature")[0], p.volume_fraction))
    haff = np.asarray(theory.haff_energy(t, e[0], f0, scene.contact.restitution))
    collisions = records.mean("collisions")[-1]
    lines = [
        f"scene {scene.name}: N = {p.number} x {scene.ensemble.members} member(s), nu = {p.volume_fraction}, "
        f"r = {scene.contact.restitution}, {int(records.step[-1])} steps of {scene.time_step:.3g} s",
        f"t = {t[-1]:.4g} s = {f0 * t[-1]:.3g} initial collision times; collisions per particle: {2 * collisions / p.number:.3g}",
        f"E_kin(t)/E_kin(0) = {e[-1] / e[0]:.4g} (Haff, eq 4.14 with tau = 6/((1-r^2) f0_E): {haff[-1] / e[0]:.4g})",
        f"m T_g: {p.mass * records.mean('temperature')[0]:.4g} J -> {p.mass * records.mean('temperature')[-1]:.4g} J",
    ]
    if scene.long_range.method != "none":
        energy = records.mean("potential_energy")
        lines.append(f"long range ({scene.long_range.method}, k = {scene.long_range.coupling:.4g}): "
                     f"potential energy {energy[0]:.4g} J -> {energy[-1]:.4g} J")
    return "\n".join(lines)


__all__ = ["build", "initial_states", "parameters", "read_records", "run", "summary"]
