"""Throughput of a vmapped ensemble against the same members run one after another.

The thesis's sweeps are many small independent runs; granjax steps them as one vmapped ensemble.
Baseline (timed in the same process): M single-member runs in sequence, each its own jitted block
of the same scene. Figure: particle-steps per second of the ensemble over the sequence, for
M = 16 members by default, N = 200 and 1000, contacts only (the demo scene). Medians over
repeats after jit warm-up; JSON and a PNG go to ``benchmarks/out/``.

    python -m benchmarks.ensemble [--members 16] [--sizes 200 1000] [--steps 200] [--repeats 5]
"""

import argparse
import json
import os
import pathlib
import platform

import granjax
from benchmarks.timing import scene_step_time


def measure(number, members, steps, repeats):
    scene = granjax.demo_scene().replace(particles={"number": number})
    single, _ = scene_step_time(scene, steps, repeats)
    ensemble, _ = scene_step_time(scene.replace(ensemble={"members": members}), steps, repeats)
    sequential = members * single  # the members run one after another, each at the single-member speed
    return {"number": number, "members": members, "seconds_per_step_single": single,
            "seconds_per_step_ensemble": ensemble, "throughput_ratio": sequential / ensemble}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--members", type=int, default=16)
    parser.add_argument("--sizes", type=int, nargs="+", default=[200, 1000])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="benchmarks/out")
    args = parser.parse_args(argv)
    rows = [measure(n, args.members, args.steps, args.repeats) for n in args.sizes]
    result = {"machine": {"platform": platform.platform(), "processor": platform.processor(),
                          "cpus": os.cpu_count()}, "rows": rows}
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "ensemble.json").write_text(json.dumps(result, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.bar([str(r["number"]) for r in rows], [r["throughput_ratio"] for r in rows])
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="N per member", ylabel=f"throughput, vmapped {args.members} / sequential",
           title="ensemble of members in one jitted step")
    fig.tight_layout()
    fig.savefig(out / "ensemble.png", dpi=120)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
