"""What every experiment script shares: its command line, how it saves a figure, and the
staged, checkpointed member runs of the thesis-size modes."""

import argparse
import json
import os
import signal
import sys
import time

import numpy as np

import granjax
from granjax.io.outputs import OutputError
from granjax.runner import checkpoint_path


def main_for(doc, name, run, argv=None, options=None):
    """``python -m experiments.NAME [--quick] [--out DIR] [...]``: call ``run(out, quick, **more)``,
    print its numbers. ``options(parser)`` may add arguments; each reaches ``run`` by its dest."""
    parser = argparse.ArgumentParser(description=doc.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="CI size (see the module docstring)")
    parser.add_argument("--out", default=f"experiments/out/{name}")
    if options is not None:
        options(parser)
    more = vars(parser.parse_args(argv))
    out, quick = more.pop("out"), more.pop("quick")
    print(json.dumps(run(out, quick, **more), indent=2, default=float))


def densities_option(choices):
    """An ``options`` for :func:`main_for`: ``--densities`` runs a subset of ``choices``."""
    def options(parser):
        parser.add_argument("--densities", type=float, nargs="+", choices=choices, help="run only these (default: all)")

    return options


def save_figure(fig, path):
    """Lay out, write as a 120 dpi PNG and close."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# Thesis-size runs last hours: each member of an experiment is its own granjax.run with an H5MD
# file and a checkpoint, deepened stage by stage (a longer integration.duration resumes the
# checkpoint), and its wall time accumulated in a shared walls.json.


def read_walls(walls_path):
    """The wall-time record :func:`run_members` keeps in ``walls_path`` ({} before the first run)."""
    return json.loads(walls_path.read_text()) if walls_path.exists() else {}


def _terminate(signum, frame):
    sys.exit(128 + signum)


def _reached(walls, key, duration):
    return walls.get(key, {"duration_s": 0.0})["duration_s"] >= duration * (1 - 1e-9)


def run_member(walls_path, key, path, scene, label):
    """Run one member to ``scene``'s duration (continuing its checkpoint), unless it is there
    already or another driver holds it (several drivers may share a folder: each takes the
    members no other is running). Its wall time is added to ``walls_path`` however the run
    ends (a SIGTERM or Ctrl-C at a session's end included); the duration only when it got there."""
    if _reached(read_walls(walls_path), key, scene.integration.duration):
        return
    resume = os.path.exists(checkpoint_path(path))
    print(f"{key}: {label} to t = {scene.integration.duration:.4g} s ({'resumed' if resume else 'new'})", flush=True)
    start = time.perf_counter()
    reached = held_elsewhere = False
    try:
        granjax.run(scene, path, resume=resume, progress=True)
        reached = True
    except OutputError as refused:
        held_elsewhere = "in use" in str(refused)
        if not held_elsewhere:
            raise
        print(f"{key}: run by another driver", flush=True)
    finally:
        if not held_elsewhere:  # that driver records its own time
            _add_wall(walls_path, key, time.perf_counter() - start, scene.integration.duration if reached else None)


def _add_wall(walls_path, key, seconds, reached):
    """Add ``seconds`` to ``key``'s wall time, under the machine record of the host that spent
    them (``machines``: one entry per host, with its seconds)."""
    from granjax.runtime.host import machine

    walls = read_walls(walls_path)  # read again: another driver may have written its members
    entry = walls.get(key, {"wall_s": 0.0, "duration_s": 0.0})
    host = machine()
    hosts = entry.get("machines", [])
    if hosts and hosts[-1]["machine"] == host:
        hosts = hosts[:-1] + [{"machine": host, "wall_s": hosts[-1]["wall_s"] + seconds}]
    else:
        hosts = hosts + [{"machine": host, "wall_s": seconds}]
    entry = {**entry, "wall_s": entry["wall_s"] + seconds, "machines": hosts}
    if reached is not None:
        # the wall time at each duration reached, so that a stage's report can be redone later
        entry["duration_s"] = reached
        entry["wall_at"] = {**entry.get("wall_at", {}), f"{reached:.9g}": entry["wall_s"]}
    walls[key] = entry
    atomic_write(walls_path, json.dumps(walls, indent=2))


def run_members(walls_path, members, poll=30.0):
    """Run every member (``(key, path, scene, label)``, see :func:`run_member`) to its scene's
    duration, waiting for those another driver holds (and taking them over if it stops);
    returns the wall-time record. A SIGTERM ends the driver as Ctrl-C does, through the members'
    clean-up (their wall time is recorded; their checkpoints are already on disk)."""
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        while True:
            for member in members:
                run_member(walls_path, *member)
            walls = read_walls(walls_path)
            if members_done(walls, members):
                return walls
            time.sleep(poll)
    finally:
        signal.signal(signal.SIGTERM, previous)


def members_done(walls, members):
    """Whether every member (``(key, path, scene, label)``) has reached its scene's duration in
    the wall-time record ``walls`` (a dict; an empty one where none is written yet)."""
    return all(_reached(walls, key, scene.integration.duration) for key, _, scene, _ in members)


def stage_wall(walls, keys, duration):
    """Wall seconds the members ``keys`` took to reach ``duration`` (their total so far where a
    run predates the per-stage record)."""
    return sum(walls[key].get("wall_at", {}).get(f"{duration:.9g}", walls[key]["wall_s"]) for key in keys)


def stack_members(members, until=None):
    """One :class:`granjax.Records` of several single-member runs, cut to their common length
    and, given ``until`` [s], to the records up to the first at or after that time (where a run
    to that duration ends: runs end on whole records), so that a stage's report does not see
    the records a deeper stage has already added."""
    length = min(len(m.time) for m in members)
    if until is not None:
        length = min(length, int(np.searchsorted(members[0].time, until * (1 - 1e-9))) + 1)
    values = {k: np.concatenate([m.values[k][:, :length] for m in members]) for k in members[0].values}
    return granjax.Records(members[0].time[:length], members[0].step[:length], values, members[0].number)


def with_outer_step(scene, strength):
    """``scene`` with the long-range outer step granjax's rule (:mod:`granjax.scenes.choice`) picks
    for its strongest member (the largest abs(``strength``) [m^3 kg^-1 s^-2]: an attraction's
    infall speed shortens the step), on the first member's initial positions; the scene's own
    strength is kept (the members' come with the run's parameters)."""
    from granjax import runner
    from granjax.scenes import choice

    strength = np.asarray(strength, float)
    first = runner.initial_states(scene)
    strongest = scene.replace(long_range={"every": 0, "strength": float(strength[np.argmax(np.abs(strength))])})
    return choice.resolved(strongest, first.position[0], first.mass[0]).replace(
        long_range={"strength": scene.long_range.strength})


def machine_line(machine):
    """One line for a summary: CPU, SIMD, cores used and the JAX version of a machine record
    (:func:`granjax.runtime.host.machine`)."""
    cores = machine["cores_usable"]
    return f"{machine['cpu']} ({machine['simd']}), {cores} core{'s' if cores > 1 else ''} used, jax {machine['jax']}"


def write_summary(path, text):
    """Write an experiment's markdown summary ``text`` (a string, or a list of lines) atomically,
    ending with the machine line of the host that computed it."""
    from granjax.runtime.host import machine

    text = text if isinstance(text, str) else "\n".join(text)
    atomic_write(path, f"{text.rstrip()}\n\nMachine: {machine_line(machine())}.\n")


def stamp_machine(h5file):
    """Put the machine record of this host on an open HDF5 file (attribute ``machine``, JSON)."""
    from granjax.runtime.host import machine

    h5file.attrs["machine"] = json.dumps(machine())


def write_results(path, numbers, indent=2):
    """Write an experiment's numbers as JSON (atomically), headed by the machine line
    (:func:`granjax.runtime.host.machine`) of the host that computed them."""
    from granjax.runtime.host import machine

    atomic_write(path, json.dumps({"machine": machine(), **{k: v for k, v in numbers.items() if k != "machine"}},
                                  indent=indent, default=float))


def atomic_write(path, text):
    """Write ``text`` to ``path`` through a temporary file, so a kill leaves the old or the new file."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
