"""The thesis's headline (sec 3.8): one full step (contacts + long range) at N = 5832.

Thesis (Xeon 3.06 GHz, 2007): direct 2.26 s, HLC H = 2 1.59 s, HLC H = 3 0.25 s per step
(235, 166 and 26 days for 9e6 steps). Here: the homogeneous periodic gas, nu = 0.076, the
thesis's methods, PME (the true periodic sum) and the periodic P3M at three tolerances (with
their short-range pair lists, and without them as a baseline), c_b = 2e8, r = 0.85,
dt = t_c/50. Every variant is compiled first, then all are timed in ``--rounds`` rounds that
visit each in turn (a median of ``--repeats`` jitted blocks of ``--steps`` steps each): this host
flips between two speeds ~1.5-2x apart, and rows timed one after another had compared different
speeds. Each row gives the median over rounds, and its ratios to the contact-only step and to
the direct step as medians of the ratios taken within each round.

The row ``auto tol=1e-3`` leaves the method and the multiple-time-stepping factor to granjax
(``method = "auto"``, ``every = 0``): what it chose is in the row. It is timed over blocks of
1000 steps (20 outer steps), long enough for the fastest particles to leave the short-range pair
list's skin, so the list's rebuilds are part of its cost.

    python -m benchmarks.thesis_step [--steps 20] [--repeats 3] [--rounds 3]
"""

import argparse
import json
import pathlib
import statistics

import numpy as np

import granjax
from benchmarks.timing import interleaved_step_times, machine, median_ratio
from granjax.runtime.host import configure_cpu

THESIS_SECONDS = {"direct": 2.26, "hlc H=2": 1.59, "hlc H=3": 0.25}


def resolved_on_start(scene):
    """The scene as a run resolves it on its first positions (:mod:`granjax.scenes.choice`)."""
    from granjax import runner
    from granjax.scenes import choice

    states = runner.initial_states(scene)
    return choice.resolved(scene, np.asarray(states.position[0]), np.asarray(states.mass[0]))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", default="benchmarks/out")
    args = parser.parse_args(argv)
    base = granjax.demo_scene().replace(particles={"number": 5832}, contact={"restitution": 0.85})
    variants = {
        "contacts only": base,
        "direct": base.replace(long_range={"method": "direct", "thesis_c": 2e8}),
        "hlc H=2": base.replace(long_range={"method": "hlc", "thesis_c": 2e8, "levels": 2, "near_field": "cells"}),
        "hlc H=3": base.replace(long_range={"method": "hlc", "thesis_c": 2e8, "levels": 3, "near_field": "cells"}),
        "hlc H=3 sphere": base.replace(long_range={"method": "hlc", "thesis_c": 2e8, "levels": 3}),
        # float32 pair sums and moments (adds ~2e-6 to the force error)
        "direct float32": base.replace(long_range={"method": "direct", "thesis_c": 2e8, "precision": "float32"}),
        "hlc H=3 float32": base.replace(long_range={"method": "hlc", "thesis_c": 2e8, "levels": 3, "near_field": "cells",
                                                    "precision": "float32"}),
        # the true periodic sum (Ewald: real space through cells, smooth PME), 5e-5 from Ewald
        "pme": base.replace(long_range={"method": "pme", "thesis_c": 2e8}),
        # the periodic, accuracy-controlled method: relative RMS force error against the Ewald sum
        "p3m tol=1e-2": base.replace(long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-2}),
        "p3m tol=1e-3": base.replace(long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-3}),
        "p3m tol=1e-4": base.replace(long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-4}),
        # the same, reading the short-range cells every step instead of the run's pair list
        "p3m tol=1e-3 no pair list": base.replace(long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-3,
                                                              "skin": 0.0}),
        "pme no pair list": base.replace(long_range={"method": "pme", "thesis_c": 2e8, "skin": 0.0}),
        # the whole P3M evaluation in float32, checked against the same tolerance
        "p3m tol=1e-3 float32": base.replace(long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-3,
                                                         "precision": "float32"}),
        "p3m tol=1e-4 float32": base.replace(long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-4,
                                                         "precision": "float32"}),
        # method and outer step left to granjax (granjax.scenes.choice): P3M at 1e-3 kicked every K steps
        "auto tol=1e-3": base.replace(long_range={"method": "auto", "thesis_c": 2e8, "tolerance": 1e-3, "every": 0}),
    }
    # a row kicked every K steps runs blocks of 20 outer steps: over 1000 steps the fastest
    # particles leave their short-range pair list's skin, so its rebuilds are in the figure
    steps = {name: args.steps if scene.long_range.method != "auto" else max(args.steps, 1000)
             for name, scene in variants.items()}
    per_step = interleaved_step_times(variants, steps, args.repeats, args.rounds)
    chosen = {name: resolved_on_start(scene).long_range.chosen for name, scene in variants.items()
              if scene.long_range.method == "auto"}
    rows = {}
    for name, samples in per_step.items():
        rows[name] = {"seconds_per_step": statistics.median(samples), "seconds_per_step_rounds": samples,
                      "ratio_to_contacts_only": median_ratio(samples, per_step["contacts only"]),
                      "direct_over_this": median_ratio(per_step["direct"], samples),
                      "thesis_seconds": THESIS_SECONDS.get(name)}
        if variants[name].long_range.method == "auto":
            rows[name]["chosen"] = chosen[name]
        if rows[name]["thesis_seconds"]:
            rows[name]["days_for_9e6_steps"] = rows[name]["seconds_per_step"] * 9e6 / 86400
        print(name, json.dumps(rows[name]), flush=True)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {"machine": machine(), "steps": args.steps, "steps_auto": steps.get("auto tol=1e-3"),
              "repeats": args.repeats, "rounds": args.rounds, "rows": rows}
    (out / "thesis_step.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    configure_cpu()
    main()
