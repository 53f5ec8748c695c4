"""From a :class:`~granjax.scenes.scene.Scene` to records and an H5MD file: the one run pipeline.

Every run, whether a cooling gas, a sweep member or a planetary ring, goes through the same
explicit phases:

1. :func:`prepare`: place the particles (:func:`initial_states`), build the integrator and its
   force model (:func:`build`), then **equilibrate** elastically (r = 1, long-range forces off
   unless ``long_range.during_equilibration``; thesis ch. 4, footnote 4), **reset** the clocks
   (:func:`reset_clocks`) and fill in the production forces;
2. :func:`produce`: record the production phase in blocks, writing H5MD, snapshots and a
   checkpoint after every block when given an output path; ``resume=True`` continues from that
   checkpoint (:func:`resume_from`) to the same numbers, bit for bit.

:func:`run` does both and returns the records; :func:`run_scene` also returns the snapshots and
the final state.
"""

import json
import os
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from granjax import initial
from granjax.analysis.records import Records
from granjax.boundary import Boundary
from granjax.constants import GRAVITATIONAL_CONSTANT
from granjax.contact.neighbors import ContactSearch
from granjax.contact.spring_dashpot import SpringDashpot
from granjax.dynamics.integrator import VelocityVerlet
from granjax.dynamics.simulation import EnergyWatchdog, Progress, simulate
from granjax.forces.model import ForceModel, Parameters
from granjax.io.checkpoint import CheckpointError, restore_run, save_run
from granjax.io.h5md import H5MDWriter, read_observable, read_records, read_scene, read_snapshots
from granjax.io.outputs import OutputError, claim_output, expected_output_bytes, writing
from granjax.registry import long_range_method
from granjax.runtime.sharding import spread_members
from granjax.scenes import choice
from granjax.state import ParticleState


class Prepared(NamedTuple):
    """A run ready to produce: the scene, its integrator, the ensemble's states and contact
    lists (member axis first) and the production :class:`Parameters`."""

    scene: object
    integrator: VelocityVerlet
    states: ParticleState
    neighbors: object
    params: Parameters


class RunResult(NamedTuple):
    """What :func:`run_scene` returns: the production records from t = 0, the snapshots
    [(time [s], positions [M, N, 3], velocities [M, N, 3])] from t = 0, and the final run."""

    records: Records
    snapshots: list
    final: Prepared


def boundary_of(scene):
    """The scene's :class:`~granjax.boundary.Boundary`."""
    return Boundary(scene.boundary.kind, scene.box)


def build(scene, positions, masses=None, *, check_time_step=True, checkpoint_state=None):
    """The integrator of a scene, its long-range term sized on ``positions`` [M, N, 3].

    ``masses`` [N] are the long-range charges (c_i = m_i; default the scene's N equal masses).
    ``check_time_step`` runs :meth:`Scene.advise` (False reproduces an unsafe run on purpose).
    ``checkpoint_state`` (a checkpoint's meta) gives the long-range term back as it was saved.
    A method or outer step left to granjax is chosen on the first member's positions.
    """
    p = scene.particles
    boundary = boundary_of(scene)
    search = contact_search(scene)
    masses = np.full(np.shape(positions)[1], p.mass) if masses is None else np.asarray(masses)
    scene = choice.resolved(scene, np.asarray(positions)[0], masses)
    time_step = scene.advise() if check_time_step else scene.time_step
    forces = ForceModel(boundary, long_range_term(scene, positions, masses, checkpoint_state), scene.central_body,
                        long_range_every=scene.long_range.every)
    return VelocityVerlet(boundary, search, forces, time_step)


def contact_search(scene):
    """The scene's :class:`~granjax.contact.neighbors.ContactSearch`: pairs within a diameter, plus the skin."""
    diameter = 2.0 * scene.particles.radius
    return ContactSearch(boundary_of(scene), cutoff=diameter, skin=scene.integration.skin * diameter,
                         brute_force=scene.integration.contact_search == "all_pairs")


def long_range_term(scene, positions, masses, checkpoint_state=None):
    """The :class:`~granjax.forces.term.LongRangeTerm` a scene asks for (or None), from the
    registry (:mod:`granjax.registry`) and the method's own settings: built for the run, or as a
    checkpoint's ``checkpoint_state`` describes it."""
    section = scene.long_range
    if section.method == "none":
        return None
    term = long_range_method(section.method).term_class()
    run = dict(box=scene.box, periodic=scene.boundary.kind == "periodic", positions=np.asarray(positions),
               charges=masses, radius=scene.particles.radius)
    if checkpoint_state is None:
        return term.for_run(section.settings, **run)
    return term.resumed(section.settings, checkpoint_state, **run)


def initial_states(scene, extra=None):
    """Stacked states of all ensemble members (member k drawn from seed + k).

    ``extra`` = (positions [K, 3], velocities [K, 3]) adds K particles to every member (a probe
    on a chosen orbit, as in thesis Fig 5.4).
    """
    p = scene.particles
    boundary = boundary_of(scene)
    radius = jnp.full((p.number,), p.radius)
    states = []
    for member in range(scene.ensemble.members):
        key = jax.random.PRNGKey(p.seed + member)
        if p.placement == "kepler_ring":
            ring = scene.ring
            dispersion = ring.dispersion or 2.0 * np.pi / scene.kepler_period * ring.thickness
            position, velocity = initial.keplerian_ring(
                key, radius, scene.central_body, boundary, ring_radius=ring.radius, width=scene.ring_width,
                thickness=ring.thickness, dispersion=dispersion)
        else:
            position_key, velocity_key = jax.random.split(key)
            position = initial.placement(p.placement, position_key, radius, boundary)
            velocity = initial.maxwellian_velocities(velocity_key, jnp.full((p.number,), p.mass), p.temperature)
        if extra is not None:
            position = jnp.concatenate([position, jnp.asarray(extra[0], float)])
            velocity = jnp.concatenate([velocity, jnp.asarray(extra[1], float)])
        n = position.shape[0]
        states.append(ParticleState.create(position, velocity, jnp.full((n,), p.radius), jnp.full((n,), p.mass)))
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *states)


def parameters(scene, restitution=None, long_range=True, members=None):
    """Per-member :class:`Parameters` (leading axis M) for the scene, or another restitution.

    ``long_range=False`` sets the strength to zero (the elastic equilibration of ch. 4);
    ``members`` defaults to the scene's ``ensemble.members``.
    """
    c = scene.contact
    law = SpringDashpot.from_restitution(
        c.restitution if restitution is None else restitution, c.contact_time, clamp_calibrated=c.clamp_calibrated
    )
    strength = scene.long_range.coupling if long_range else 0.0
    params = Parameters(contact=law, strength=jnp.asarray(strength, dtype=float))
    members = scene.ensemble.members if members is None else members
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (members,) + jnp.shape(x)), params)


def reset_clocks(states):
    """States with time, step and collision count back at zero (after an equilibration)."""
    return states.set(time=jnp.zeros_like(states.time), step=jnp.zeros_like(states.step),
                      collisions=jnp.zeros_like(states.collisions))


def watchdog_of(scene):
    """The scene's :class:`~granjax.dynamics.simulation.EnergyWatchdog`, or None when it is off."""
    gain = scene.integration.watchdog
    return EnergyWatchdog(gain) if gain > 0.0 else None


def equilibrate(scene, integrator, states, neighbors, duration=None):
    """Elastic phase (r = 1) of ``duration`` seconds (default ``integration.equilibration``),
    the clocks reset after it; returns (states, neighbors)."""
    duration = scene.integration.equilibration if duration is None else duration
    steps = round(duration / integrator.time_step)
    if steps > 0:
        elastic = parameters(scene, restitution=1.0, long_range=scene.long_range.during_equilibration,
                             members=states.position.shape[0])
        every = integrator.force_fn.multiple_time_step
        per_record = max(every, min(steps, 1000) // every * every)
        states, neighbors, _ = simulate(
            integrator, integrator.initialize(states, neighbors, elastic), neighbors, elastic,
            records=max(1, steps // per_record), record_every=per_record, records_per_block=50,
            watchdog=watchdog_of(scene))
    return reset_clocks(states), neighbors


def prepare(scene, *, extra=None, check_time_step=True):
    """Phase 1: place, build, equilibrate, reset the clocks and fill in the production forces.

    ``extra`` adds particles (:func:`initial_states`); ``check_time_step=False`` skips the
    time-step advisor (:func:`build`). A long-range method or outer step left to granjax is
    chosen on the first member's positions (:func:`granjax.scenes.choice.resolved`); the
    returned run holds the resolved scene.
    """
    states = initial_states(scene, extra)
    scene = choice.resolved(scene, np.asarray(states.position[0]), np.asarray(states.mass[0]))
    integrator = build(scene, states.position, np.asarray(states.mass[0]), check_time_step=check_time_step)
    members = scene.ensemble.members
    neighbors = integrator.allocate(states)
    params = parameters(scene)
    states, neighbors, params = spread_members((states, neighbors, params), members)
    states, neighbors = equilibrate(scene, integrator, states, neighbors)
    return Prepared(scene, integrator, integrator.initialize(states, neighbors, params), neighbors, params)


def checkpoint_path(output):
    """Where a run with H5MD ``output`` keeps its checkpoint."""
    return f"{output}.ckpt"


def resume_from(scene, output):
    """A :class:`Prepared` run continued from the checkpoint of ``output`` (the scene must be the
    one that wrote it, up to ``integration.duration``), with the records done so far."""
    checkpoint = None if output is None else checkpoint_path(output)
    if checkpoint is None or not os.path.exists(checkpoint):
        raise OutputError(f"resume: no checkpoint {checkpoint!r} to resume from ({output!r} is left as it is); "
                          "start again with --overwrite (overwrite=True), or choose another output")
    if choice.needs_choice(scene):  # keep what the first sitting chose, on its first positions
        scene = scene.replace(long_range=read_scene(output).long_range.to_values())
    try:
        states, neighbors, meta = restore_run(checkpoint, contact_search(scene),
                                              lambda recorded: same_identity(recorded, scene))
    except CheckpointError as damaged:
        raise CheckpointError(f"{damaged}: {last_records(output)}; rerun without --resume (with --overwrite), or "
                              "restore the checkpoint from a copy") from None
    written = last_step(output)
    if written is None or written < int(states.step[0]):
        raise OutputError(f"resume: {output!r} ends at step {written}, before its checkpoint {checkpoint!r} (step "
                          f"{int(states.step[0])}): the two files do not belong together; rerun without --resume "
                          "(with --overwrite)")
    integrator = build(scene, states.position, np.asarray(states.mass[0]), checkpoint_state=meta)
    states, neighbors, params = spread_members((states, neighbors, parameters(scene)), scene.ensemble.members)
    return Prepared(scene, integrator, states, neighbors, params), int(meta["records_done"])


def _records_end(output):
    """(step, time [s]) of the last record of an H5MD output; None when it holds none; the
    exception when it cannot be read."""
    try:
        step, time, _ = read_observable(output, "kinetic_energy")
    except (OSError, KeyError) as error:
        return error
    return (int(step[-1]), float(time[-1])) if len(step) else None


def last_step(output):
    """The last step recorded in an H5MD output, or None when it holds none or cannot be read."""
    end = _records_end(output)
    return end[0] if isinstance(end, tuple) else None


def last_records(output):
    """Where the records of ``output`` end, in words (for fault messages)."""
    end = _records_end(output)
    if isinstance(end, Exception):
        return f"its records file {output!r} cannot be read either ({end})"
    if end is None:
        return f"its records file {output!r} holds no record"
    return f"the last good records are in {output!r}, to step {end[0]} (t = {end[1]:.6g} s)"


def production_records(scene, time_step):
    """Records of ``integration.record_every`` steps of ``time_step`` [s] that production writes
    after its first: ``integration.duration`` rounded to whole records (at least one)."""
    return max(1, round(scene.integration.duration / time_step / scene.integration.record_every))


def produce(prepared, output=None, *, done=None, progress=None):
    """Phase 2: record ``integration.duration`` seconds of production; returns a :class:`RunResult`.

    With an ``output`` path every accepted block is appended to an H5MD file (records, and a
    snapshot every ``output.snapshot_every`` records) and the run checkpointed, so a killed run
    leaves a readable file up to its last good block, and the result is read back from it
    (without a path, the snapshots are kept in memory). ``done`` (from :func:`resume_from`) marks a
    resumed run: its file is continued from there.
    ``progress`` is a tqdm-like bar.
    """
    from granjax import __version__

    scene, states = prepared.scene, prepared.states
    resumed = done is not None
    done = done or 0
    members, number = states.position.shape[:2]
    record_every = scene.integration.record_every
    total = production_records(scene, prepared.integrator.time_step)
    checkpoint = None if output is None else checkpoint_path(output)
    kept = [(float(states.time[0]), np.asarray(states.position), np.asarray(states.velocity))]
    first = Records.from_states(states)
    writer = None
    saved = {"step": int(states.step[0]), "time": float(states.time[0])}

    def saved_whole():
        return (f"The records and checkpoint {checkpoint!r} up to step {saved['step']} (t = {saved['time']:.6g} s) "
                "are intact")

    with writing(output, saved_whole):
        if resumed:
            writer = H5MDWriter.reopen(output, members=members, number=number)
            writer.truncate(int(states.step[0]))
        elif output is not None:
            writer = H5MDWriter(output, scene=scene, boundary=prepared.integrator.boundary, members=members,
                                number=number, version=__version__, radius=states.radius)
            writer.append_records(first)
            writer.append_snapshot(int(states.step[0]), *kept[0])
            save_run(checkpoint, states, prepared.neighbors, 0, identity(scene), prepared.integrator)
    since_snapshot = 0

    def on_block(states, neighbors, block, integrator):
        nonlocal done, since_snapshot
        done += len(block.time)
        since_snapshot += len(block.time)
        every = scene.output.snapshot_every
        snapshot = bool(every) and since_snapshot >= every
        if snapshot:
            since_snapshot = 0
            frame = (float(states.time[0]), np.asarray(states.position), np.asarray(states.velocity))
        if writer is None:
            kept.extend([frame] if snapshot else [])
            return
        with writing(output, saved_whole):
            writer.append_records(block)
            if snapshot:
                writer.append_snapshot(int(states.step[0]), *frame)
            save_run(checkpoint, states, neighbors, done, identity(scene), integrator)
        saved.update(step=int(states.step[0]), time=float(states.time[0]))

    states, neighbors, recorded = simulate(
        prepared.integrator, states, prepared.neighbors, prepared.params, records=total - done,
        record_every=record_every, records_per_block=scene.integration.records_per_block,
        progress=Progress(on_block=on_block, bar=progress), watchdog=watchdog_of(scene))
    final = prepared._replace(states=states, neighbors=neighbors)
    if output is not None:  # the file holds every snapshot; memory only the first
        return RunResult(read_records(output, number), read_snapshots(output), final)
    return RunResult(first if recorded is None else first.concatenate(recorded), kept, final)


def run_scene(scene, output=None, *, resume=False, progress=False, overwrite=False):
    """Run ``scene`` (both phases); returns a :class:`RunResult` (records, snapshots, final run).

    With an ``output`` the run first claims it (:func:`granjax.io.outputs.claim_output`: a
    writable folder, room on the disk, no other run on it, an existing file only with ``resume``
    or ``overwrite``) and holds it to the end."""
    if output is None:
        return _run_scene(scene, None, resume, progress)
    output = os.fspath(output)
    with claim_output(output, resume=resume, overwrite=overwrite, expected_bytes=output_bytes(scene)):
        return _run_scene(scene, output, resume, progress)


def _run_scene(scene, output, resume, progress):
    prepared, done = resume_from(scene, output) if resume else (prepare(scene), None)
    every = scene.integration.record_every
    # the steps the production records take, a resumed run's bar starting where its file ends
    steps = production_records(scene, prepared.integrator.time_step) * every
    with tqdm(total=steps, initial=(done or 0) * every, unit="step", disable=not progress, dynamic_ncols=True) as bar:
        return produce(prepared, output, done=done, progress=bar)


def output_bytes(scene):
    """Bytes a run of ``scene`` writes (:func:`granjax.io.outputs.expected_output_bytes`); the
    checkpoint is taken at ~512 B a particle (state, contact and long-range lists)."""
    members, number = scene.ensemble.members, scene.particles.number
    records = round(scene.integration.duration / scene.time_step / scene.integration.record_every) + 1
    every = scene.output.snapshot_every
    snapshots = 1 + (records // every if every else 0)
    return expected_output_bytes(members, number, records, snapshots, 512 * members * number)


def run(scene, output=None, *, resume=False, progress=False, overwrite=False):
    """Run ``scene``; returns the production :class:`~granjax.analysis.records.Records` from t = 0.

    Args:
      scene: a validated :class:`Scene`.
      output: H5MD path, or None to keep records in memory only. An existing file is never
        replaced silently: it needs ``resume`` or ``overwrite``, and a second run on an output
        in use is refused (:class:`granjax.io.outputs.OutputError`).
      resume: continue from ``output + ".ckpt"``; the scene must be the same except for
        ``integration.duration``, so a finished run can also be extended.
      progress: show a progress bar with ETA and the current temperature.
      overwrite: replace an existing ``output`` (and its checkpoint) by a new run.
    """
    return run_scene(scene, output, resume=resume, progress=progress, overwrite=overwrite).records


def identity(scene):
    """What a checkpoint must match to be resumed: the scene less its duration (a resume may extend)."""
    data = scene.to_dict()
    data["integration"] = {k: v for k, v in data["integration"].items() if k != "duration"}
    return json.dumps(data, sort_keys=True)


def same_identity(recorded, scene):
    """Whether a checkpoint's recorded :func:`identity` is ``scene``'s. It is read back as a scene
    first, so that one an earlier granjax wrote, without the keys added since, matches where those
    keys take their defaults (``long_range.chosen``, for one)."""
    if recorded == identity(scene):
        return True
    from granjax.scenes.scene import Scene

    try:
        return identity(Scene.from_dict(json.loads(recorded), name=scene.name)) == identity(scene)
    except (ValueError, TypeError):  # not a scene this granjax can read: not this run's
        return False


def summary(scene, records, snapshots=None):
    """Short human-readable summary of a finished run: the Enskog/Haff comparison of a cooling
    gas, or energy, virial ratio, temperatures and width of a ring (with its ``snapshots``)."""
    if scene.central_body is not None and snapshots:
        return _ring_summary(scene, records, snapshots)
    from granjax.analysis.observables import haff_comparison

    p = scene.particles
    cooling = haff_comparison(scene, records, windows=1)
    t = records.time
    collisions = records.mean("collisions")[-1]
    lines = [
        f"scene {scene.name}: N = {p.number} x {scene.ensemble.members} member(s), nu = {scene.volume_fraction:.4g}, "
        f"r = {scene.contact.restitution}, {int(records.step[-1])} steps of {scene.time_step:.3g} s",
        f"t = {t[-1]:.4g} s = {cooling['collision_times'][-1]:.3g} initial collision times; collisions per particle: "
        f"{2 * collisions / p.number:.3g}",
        f"E_kin(t)/E_kin(0) = {cooling['energy_ratio'][-1]:.4g} (Haff, eq 4.14 with tau = 6/((1-r^2) f0_E): "
        f"{cooling['haff_ratio'][-1]:.4g})",
        f"m T_g: {p.mass * records.mean('temperature')[0]:.4g} J -> {p.mass * records.mean('temperature')[-1]:.4g} J",
    ]
    if scene.long_range.method != "none":
        energy = records.mean("potential_energy")
        lines.append(f"long range ({scene.long_range.method}, k = {scene.long_range.coupling:.4g}, every "
                     f"{scene.long_range.every} step(s)): potential energy {energy[0]:.4g} J -> {energy[-1]:.4g} J")
        if scene.long_range.chosen:
            lines.append(f"chosen by granjax: {scene.long_range.chosen}")
    return "\n".join(lines)


def _ring_summary(scene, records, snapshots):
    from granjax.rings import observables

    central = scene.central_body
    (_, p0, v0), (_, p1, v1) = snapshots[0], snapshots[-1]
    total = records["kinetic_energy"][0] + records["external_energy"][0] + records["potential_energy"][0]
    potential = records["external_energy"][0] + records["potential_energy"][0]
    ring_lines = [
        f"E_tot(t)/E_tot(0) = {total[-1] / total[0]:.6f}; virial ratio -<E_kin>/<E_pot> = "
        f"{float(observables.virial_ratio(records['kinetic_energy'][0], potential)):.4f} (eq 5.4: 0.5)",
        f"T_g (eq 5.2): {observables.ring_temperature(v0[0]):.3e} -> {observables.ring_temperature(v1[0]):.3e}; "
        f"dispersion about Kepler flow: {observables.kepler_dispersion(p0[0], v0[0], central):.3e} -> "
        f"{observables.kepler_dispersion(p1[0], v1[0], central):.3e} m^2/s^2",
        f"radial variance: {observables.radial_moments(p0[0], central)[2]:.3e} -> "
        f"{observables.radial_moments(p1[0], central)[2]:.3e} m^2",
    ]
    lr = scene.long_range
    head = (f"ring {scene.name}: N = {scene.particles.number}, R_0 = {scene.ring.radius:g} m, "
            f"r = {scene.contact.restitution}, c_e = {-lr.coupling / GRAVITATIONAL_CONSTANT:g} ({lr.method}), "
            f"{int(records.step[-1])} steps of {scene.time_step:g} s = {records.time[-1] / scene.kepler_period:.3g} "
            f"T_Kep; collisions {int(records['collisions'][0, -1])}")
    return "\n".join([head, *ring_lines])


__all__ = ["Prepared", "RunResult", "build", "equilibrate", "initial_states", "parameters", "prepare", "produce",
           "read_records", "reset_clocks", "resume_from", "run", "run_scene", "summary"]
