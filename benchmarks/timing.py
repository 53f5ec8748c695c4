"""Timing helper shared by the benchmarks: median wall time after a jit warm-up call."""

import argparse
import json
import pathlib
import statistics
import time

import jax

from granjax.runtime.host import machine  # noqa: F401  (every benchmark's report carries it)


def arguments(doc, sizes, argv=None, extra=None):
    """Parse a benchmark's command line (``--sizes`` unless ``sizes`` is None, ``--repeats``,
    ``--out``, plus ``extra(parser)``); returns (args, output folder, created)."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    if sizes is not None:
        parser.add_argument("--sizes", type=int, nargs="+", default=list(sizes))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="benchmarks/out")
    if extra is not None:
        extra(parser)
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return args, out


def median_time(fn, repeats):
    """(median seconds of ``fn()`` over ``repeats`` calls after one warm-up, last result)."""
    result = jax.block_until_ready(fn())
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = jax.block_until_ready(fn())
        samples.append(time.perf_counter() - start)
    return statistics.median(samples), result


def prepared_block(scene, steps, spread=True):
    """A scene's jitted block of ``steps`` steps, compiled and ready to time: ``(call, states,
    integrator)``, where ``call()`` runs the block from the scene's initial ``states`` and returns
    (final states, neighbours).

    A list that overflows in the warm-up call is grown (as a run would) and the block rebuilt,
    so every timed call is that of a correct run. ``spread=False`` keeps every member on one
    device.
    """
    from granjax import runner
    from granjax.dynamics import simulation
    from granjax.runtime.sharding import member_mesh_of, spread_members

    states = runner.initial_states(scene)
    integrator = runner.build(scene, states.position)
    neighbors = integrator.allocate(states)
    params = runner.parameters(scene)
    states = integrator.initialize(states, neighbors, params)
    # as granjax.run does: members spread over the devices (cores) when they divide evenly
    if spread:
        states, neighbors, params = spread_members((states, neighbors, params), scene.ensemble.members)
    while True:
        block = simulation._block_fn(integrator, steps, 1, member_mesh_of(states))
        out = jax.block_until_ready(block(states, neighbors, params))
        redo = simulation.regrown(integrator, states, neighbors, out[0], out[1])  # more room, as a run gets
        if redo is None:
            return (lambda: block(states, neighbors, params)), states, integrator
        integrator, neighbors = redo


def scene_step_run(scene, steps, repeats, spread=True):
    """Median seconds per step of a scene's jitted block of ``steps`` steps (:func:`prepared_block`),
    with the states it started from and ended at and the integrator (their physics can then be
    compared)."""
    call, states, integrator = prepared_block(scene, steps, spread)
    seconds, out = median_time(call, repeats)
    return seconds / steps, states, out[0], integrator


def interleaved_times(calls, repeats, rounds):
    """Seconds of each of ``calls`` (name -> function), timed in ``rounds`` rounds that visit
    every call in turn, a median of ``repeats`` calls each: {name: [seconds per round]}.

    This host's speed flips between two levels ~1.5-2x apart with unchanged code, for seconds to
    minutes; rows timed one after another then compare different speeds. Within a round the rows
    are seconds apart, so ratios taken per round compare like with like.
    """
    times = {name: [] for name in calls}
    for _ in range(rounds):
        for name, call in calls.items():
            times[name].append(median_time(call, repeats)[0])
    return times


def interleaved_step_times(scenes, steps, repeats, rounds):
    """Seconds per step, one figure a round, of each scene's jitted block of ``steps`` steps
    (name -> scene; ``steps`` an int, or name -> int): every block compiled first
    (:func:`prepared_block`), then all timed by :func:`interleaved_times`."""
    steps = steps if isinstance(steps, dict) else dict.fromkeys(scenes, steps)
    calls = {}
    for name, scene in scenes.items():
        calls[name] = prepared_block(scene, steps[name])[0]
        print("compiled", name, flush=True)
    return {name: [t / steps[name] for t in samples]
            for name, samples in interleaved_times(calls, repeats, rounds).items()}


def median_ratio(samples, baseline):
    """The median over rounds of the ratio of two rows' per-round times."""
    return statistics.median(a / b for a, b in zip(samples, baseline))


def scene_step_time(scene, steps, repeats, spread=True):
    """Median seconds per step of a scene's jitted block (:func:`scene_step_run`) and its
    initial positions of member 0."""
    seconds, states, _, _ = scene_step_run(scene, steps, repeats, spread)
    return seconds, states.position[0]


def traced_phases(fn, args, innermost_first, rest, calls=1):
    """Where a jitted ``fn(*args)``'s time goes: ({phase: microseconds of its XLA kernels per
    call}, kernels per call) from a ``jax.profiler`` trace (Perfetto, no TensorBoard needed) of
    ``calls`` calls after a warm-up. A kernel belongs to the first name of ``innermost_first``
    among the ``jax.named_scope``s in its op name, else to ``rest``. The tracer adds a fixed
    cost to every kernel, so compare shares, and time untraced."""
    import collections
    import glob
    import gzip
    import json
    import re
    import shutil
    import tempfile

    jax.block_until_ready(fn(*args))
    folder = tempfile.mkdtemp(prefix="granjax-profile-")
    with jax.profiler.trace(folder, create_perfetto_trace=True):
        for _ in range(calls):
            jax.block_until_ready(fn(*args))
    trace = json.load(gzip.open(sorted(glob.glob(f"{folder}/**/*perfetto_trace.json.gz", recursive=True))[-1]))
    shutil.rmtree(folder, ignore_errors=True)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    scopes = {}
    for line in fn.lower(*args).compile().as_text().splitlines():
        found = re.match(r'\s*(?:ROOT )?%([\w.\-]+) = .*?op_name="([^"]*)"', line)
        if found:
            parts = found.group(2).split("/")
            scopes[found.group(1)] = next((phase for phase in innermost_first if phase in parts), rest)
    by_phase = collections.Counter()
    kernels = 0
    for event in events:
        name = event.get("name", "")
        if event.get("ph") != "X" or name.startswith(("$", "Thunk", "Pjit", "end: ", "CommonPjRt")):
            continue
        by_phase[scopes.get(name, rest)] += event.get("dur", 0) / calls
        kernels += 1
    return by_phase, kernels / calls


def write_report(out, name, report, table):
    """``out/NAME.json`` (the report, machine record included) and ``out/NAME.md``: the machine
    line, then ``table`` (markdown lines)."""
    out = pathlib.Path(out)
    (out / f"{name}.json").write_text(json.dumps(report, indent=2))
    (out / f"{name}.md").write_text(f"machine: {json.dumps(report['machine'])}\n\n" + "\n".join(table) + "\n")
    print("\n".join(table))
