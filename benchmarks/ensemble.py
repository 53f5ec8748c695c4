"""Throughput of a vmapped ensemble against the same members run one after another.

The thesis's sweeps are many small independent runs; granjax steps them as one ensemble: the
members' contacts are one flat system (one gather and one scatter for all), and the members are
spread over the CPU's cores (granjax makes each core a JAX device; each steps its members with
``shard_map``). Baseline (timed in the same process): M single-member runs in sequence, each its
own jitted block of the same scene. Figure: particle-steps per second of the ensemble over the
sequence, for M = 16 and 64 members, N = 200 and 1000, contacts only (the demo scene); the same
ratio with every member on one device is reported beside it, to show what the cores add, and
one system of all the members' particles (M N at the same density), the speed batching can
approach on one device.
Medians over repeats after jit warm-up; JSON and a PNG go to ``benchmarks/out/``.

    python -m benchmarks.ensemble [--members 16 64] [--sizes 200 1000] [--steps 200] [--repeats 5]
"""

import argparse
import json
import pathlib

import jax

import granjax
from benchmarks.timing import scene_step_time
from granjax.runtime.host import configure_cpu, machine


def measure(number, members, single, steps, repeats):
    scene = granjax.demo_scene().replace(particles={"number": number}, ensemble={"members": members})
    ensemble, _ = scene_step_time(scene, steps, repeats)
    one_device, _ = scene_step_time(scene, steps, repeats, spread=False)
    # what batching can approach: one system of all the members' particles at the same density
    merged, _ = scene_step_time(granjax.demo_scene().replace(particles={"number": members * number}), steps, repeats)
    sequential = members * single  # the members run one after another, each at the single-member speed
    return {"number": number, "members": members, "seconds_per_step_single": single,
            "seconds_per_step_ensemble": ensemble, "seconds_per_step_ensemble_one_device": one_device,
            "throughput_ratio": sequential / ensemble, "throughput_ratio_one_device": sequential / one_device,
            "seconds_per_step_one_system": merged, "one_system_over_ensemble_one_device": merged / one_device,
            "throughput_ratio_one_system": sequential / merged}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--members", type=int, nargs="+", default=[16, 64])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200, 1000])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="benchmarks/out")
    args = parser.parse_args(argv)
    rows = []
    for number in args.sizes:
        single, _ = scene_step_time(granjax.demo_scene().replace(particles={"number": number}), args.steps, args.repeats)
        for members in args.members:
            rows.append(measure(number, members, single, args.steps, args.repeats))
            print(json.dumps(rows[-1]), flush=True)
    result = {"machine": {**machine(), "devices": len(jax.devices())},
              "rows": rows}
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "ensemble.json").write_text(json.dumps(result, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    labels = [f"{r['members']} x {r['number']}" for r in rows]
    x = range(len(rows))
    ax.bar([i - 0.2 for i in x], [r["throughput_ratio"] for r in rows], 0.4, label=f"{len(jax.devices())} devices (cores)")
    ax.bar([i + 0.2 for i in x], [r["throughput_ratio_one_device"] for r in rows], 0.4, label="one device")
    ax.set_xticks(list(x), labels)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="members x N per member", ylabel="throughput, ensemble / sequential",
           title="ensemble of members in one jitted step")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "ensemble.png", dpi=120)


if __name__ == "__main__":
    configure_cpu()
    main()
