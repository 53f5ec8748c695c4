"""What every experiment script shares: its command line, how it saves a figure, and the
staged, checkpointed member runs of the thesis-size modes."""

import argparse
import json
import os
import time

import numpy as np

import granjax
from granjax.io.outputs import OutputError


def main_for(doc, name, run, argv=None):
    """``python -m experiments.NAME [--quick] [--out DIR]``: call ``run(out, quick)``, print its numbers."""
    parser = argparse.ArgumentParser(description=doc.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="CI size (see the module docstring)")
    parser.add_argument("--out", default=f"experiments/out/{name}")
    args = parser.parse_args(argv)
    print(json.dumps(run(args.out, args.quick), indent=2, default=float))


def save_figure(fig, path):
    """Lay out, write as a 120 dpi PNG and close."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# Thesis-size runs last hours: each member of an experiment is its own granjax.run with an H5MD
# file and a checkpoint, deepened stage by stage (a longer integration.duration resumes the
# checkpoint), and its wall time accumulated in a shared walls.json.


def _walls(walls_path):
    return json.loads(walls_path.read_text()) if walls_path.exists() else {}


def _reached(walls, key, duration):
    return walls.get(key, {"duration_s": 0.0})["duration_s"] >= duration * (1 - 1e-9)


def run_member(walls_path, key, path, scene, label):
    """Run one member to ``scene``'s duration (continuing its checkpoint), unless it is there
    already or another driver holds it (several drivers may share a folder: each takes the
    members no other is running)."""
    if _reached(_walls(walls_path), key, scene.integration.duration):
        return
    resume = os.path.exists(granjax.runner.checkpoint_path(path))
    print(f"{key}: {label} to t = {scene.integration.duration:.4g} s ({'resumed' if resume else 'new'})", flush=True)
    start = time.perf_counter()
    try:
        granjax.run(scene, path, resume=resume, progress=True)
    except OutputError as refused:
        if "in use" not in str(refused):
            raise
        print(f"{key}: run by another driver", flush=True)
        return
    walls = _walls(walls_path)  # read again: another driver may have written its members
    wall = walls.get(key, {"wall_s": 0.0})["wall_s"] + time.perf_counter() - start
    # the wall time at each duration reached, so that a stage's report can be redone later
    stages = {**walls.get(key, {}).get("wall_at", {}), f"{scene.integration.duration:.9g}": wall}
    walls[key] = {"wall_s": wall, "duration_s": scene.integration.duration, "wall_at": stages}
    atomic_write(walls_path, json.dumps(walls, indent=2))


def run_members(walls_path, members, poll=30.0):
    """Run every member (``(key, path, scene, label)``, see :func:`run_member`) to its scene's
    duration, waiting for those another driver holds (and taking them over if it stops);
    returns the wall-time record."""
    while True:
        for member in members:
            run_member(walls_path, *member)
        walls = _walls(walls_path)
        if all(_reached(walls, key, scene.integration.duration) for key, _, scene, _ in members):
            return walls
        time.sleep(poll)


def stage_wall(walls, keys, duration):
    """Wall seconds the members ``keys`` took to reach ``duration`` (their total so far where a
    run predates the per-stage record)."""
    return sum(walls[key].get("wall_at", {}).get(f"{duration:.9g}", walls[key]["wall_s"]) for key in keys)


def stack_members(members, until=None):
    """One :class:`granjax.Records` of several single-member runs, cut to their common length
    and, given ``until`` [s], to the records at or before that time (a stage's report must not
    see the records a deeper stage has already added)."""
    length = min(len(m.time) for m in members)
    if until is not None:
        length = min(length, int(np.searchsorted(members[0].time, until * (1 + 1e-9), side="right")))
    values = {k: np.concatenate([m.values[k][:, :length] for m in members]) for k in members[0].values}
    return granjax.Records(members[0].time[:length], members[0].step[:length], values, members[0].number)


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
