"""How long a new user waits: ``granjax run`` of the demo gas at N = 1e4 for 20 steps.

Every run is a fresh interpreter, as a user's would be:
- ``granjax run`` cold (an empty compilation cache) and warm (the cache the cold run filled),
  wall time of the whole command (import, preparation, compile or cache load, 20 steps,
  output written);
- the preparation's phases (``granjax.runner.prepare`` taken apart: import, placement and
  velocities, contact lists, contact law, first forces), cold in another empty cache and warm;
  "ready" is the preparation after import, what stands between a scene and its first step.
Medians over ``--repeats`` warm runs; JSON with the machine line to ``benchmarks/out/start_up.json``.
Run it under ``taskset -c 0`` for one core.

    python -m benchmarks.start_up [--number 10000] [--repeats 3]
"""

import json
import os
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import time

STEPS = 20
PHASES = ["import", "placement", "contact_lists", "contact_law", "first_forces", "ready"]


def scene_text(number):
    """The demo scene with ``number`` particles, no equilibration and 20 steps recorded twice."""
    text = (pathlib.Path(__file__).parents[1] / "granjax" / "scenes" / "demo.toml").read_text()
    steps_per_contact = int(re.search(r"^steps_per_contact = (\d+)", text, re.M).group(1))
    contact_time = float(re.search(r"^contact_time = ([0-9.e-]+)", text, re.M).group(1))
    for key, value in [("number", number), ("duration", STEPS * contact_time / steps_per_contact),
                       ("equilibration", 0.0), ("record_every", STEPS // 2), ("records_per_block", 2),
                       ("snapshot_every", 1)]:
        text = re.sub(rf"^{key} = .*$", f"{key} = {value!r}", text, count=1, flags=re.M)
    return text


def phases(path):
    """Seconds of each phase of preparing the scene at ``path`` in this (fresh) interpreter."""
    began = time.perf_counter()
    from granjax.runtime import compilation_cache
    from granjax.runtime.host import configure_cpu

    configure_cpu()
    compilation_cache.enable()
    import jax
    import numpy as np

    from granjax import runner
    from granjax.scenes.files import load_scene

    seconds = {"import": time.perf_counter() - began}
    ready = time.perf_counter()
    scene = load_scene(path)

    def timed(name, fn, *args):
        start = time.perf_counter()
        result = jax.block_until_ready(fn(*args))
        seconds[name] = time.perf_counter() - start
        return result

    states = timed("placement", runner.initial_states, scene)
    integrator = runner.build(scene, states.position, np.asarray(states.mass[0]))
    contacts = timed("contact_lists", integrator.allocate, states)
    params = timed("contact_law", runner.parameters, scene)
    states, contacts, params = runner.spread_members((states, contacts, params), scene.ensemble.members)
    timed("first_forces", integrator.initialize, states, contacts, params)
    seconds["ready"] = time.perf_counter() - ready
    return seconds


def fresh(arguments, cache):
    """Wall seconds and stdout of ``python arguments...`` in a fresh interpreter using ``cache``."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *arguments], capture_output=True, text=True, check=True,
                          env={**os.environ, "GRANJAX_COMPILATION_CACHE": str(cache)})
    return time.perf_counter() - start, done.stdout


def main(argv=None):
    from benchmarks.timing import arguments, machine  # not at the top: --phases times JAX's import

    args, out = arguments(__doc__, None, argv, lambda p: p.add_argument("--number", type=int, default=10000))
    with tempfile.TemporaryDirectory() as folder:
        folder = pathlib.Path(folder)
        scene = folder / "start_up.toml"
        scene.write_text(scene_text(args.number))
        run = ["-m", "granjax.cli", "run", str(scene), "-o", str(folder / "run.h5"), "--overwrite", "--no-progress"]
        measure = ["-m", "benchmarks.start_up", "--phases", str(scene)]

        def phase_times(cache):
            return json.loads(fresh(measure, cache)[1].splitlines()[-1])

        cold_phases = phase_times(folder / "phases_cache")
        cold, _ = fresh(run, folder / "cache")
        warm = [fresh(run, folder / "cache")[0] for _ in range(args.repeats)]
        warm_phases = [phase_times(folder / "cache") for _ in range(args.repeats)]
    report = {
        "machine": machine(), "number": args.number, "steps": STEPS, "repeats": args.repeats,
        "cold_run_s": cold, "warm_run_s": statistics.median(warm), "warm_run_samples_s": warm,
        "cold_phases_s": cold_phases,
        "warm_phases_s": {k: statistics.median(p[k] for p in warm_phases) for k in PHASES},
    }
    (out / "start_up.json").write_text(json.dumps(report, indent=2))
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--phases"]:
        print(json.dumps(phases(sys.argv[2])))
    else:
        main()
