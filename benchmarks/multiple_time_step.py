"""Multiple time stepping with the fast periodic method: energy error and cost per step against K.

The ch. 4 periodic scene with the thesis's repulsion (c_b = 2e8, nu = 0.076), the long-range
force from P3M at tolerance 1e-3 applied as an impulse every K steps (r-RESPA, the scene's
``long_range.every``), contacts every step (dt = t_c/50):

* energy: an elastic run (r = 1) of N = 1000 over ``--duration`` seconds; the largest relative
  deviation of the total energy (kinetic + elastic + long-range) from its start, for each K,
  beside the same run with the direct (minimum-image) sum at K = 1, whose deviation is velocity
  Verlet's own;
* cost: seconds per step at the thesis's N = 5832 for each K (medians of ``--repeats`` blocks of
  ``lcm(K)`` steps after warm-up), as a ratio to the contact-only step, and the days a 9e6-step
  thesis run would take. Every variant is compiled first and all are timed in ``--rounds``
  rounds that visit each in turn (the host flips between two speeds ~1.5-2x apart); a row gives
  the median over rounds, and its ratio is the median of the ratios taken within each round.

Both for P3M in float64 (rows ``p3m K=...``) and in float32 (``p3m float32 K=...``, the same
tolerance checked in float32).

    python -m benchmarks.multiple_time_step [--duration 0.1] [--repeats 3] [--rounds 3]
"""

import json
import math
import statistics

import numpy as np

import granjax
from benchmarks.timing import arguments, interleaved_step_times, machine, median_ratio
from granjax.runtime.host import configure_cpu

EVERY = (1, 5, 10, 25, 50, 125, 250)
PRECISIONS = {"p3m": "float64", "p3m float32": "float32"}  # row prefix -> long_range.precision


def energy_error(scene):
    records = granjax.run(scene)
    energy = records["kinetic_energy"][0] + records["elastic_energy"][0] + records["potential_energy"][0]
    return float(np.max(np.abs(energy / energy[0] - 1.0)))


def main(argv=None):
    def extra(parser):
        parser.add_argument("--duration", type=float, default=0.1)
        parser.add_argument("--rounds", type=int, default=3)

    args, out = arguments(__doc__, None, argv, extra=extra)
    base = granjax.demo_scene()
    long_range = {"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-3, "during_equilibration": True}
    elastic = base.replace(contact={"restitution": 1.0},
                           integration={"duration": args.duration, "equilibration": 0.0, "record_every": 250,
                                        "records_per_block": 10})
    rows = {"direct K=1": {"energy_error": energy_error(elastic.replace(
        long_range={**long_range, "method": "direct"}))}}
    print(rows, flush=True)
    for prefix, precision in PRECISIONS.items():
        for every in EVERY:
            scene = elastic.replace(long_range={**long_range, "every": every, "precision": precision})
            rows[f"{prefix} K={every}"] = {"every": every, "precision": precision, "energy_error": energy_error(scene)}
            print(every, rows[f"{prefix} K={every}"], flush=True)
    thesis = base.replace(particles={"number": 5832}, contact={"restitution": 0.85})
    steps = math.lcm(*EVERY)  # every K sees the same number of outer steps per block
    scenes = {"contacts only": thesis}
    for prefix, precision in PRECISIONS.items():
        for every in EVERY:
            scenes[f"{prefix} K={every}"] = thesis.replace(long_range={**long_range, "every": every,
                                                                      "precision": precision})
    per_step = interleaved_step_times(scenes, steps, args.repeats, args.rounds)
    rows["contacts only"] = {}
    for name, samples in per_step.items():
        seconds = statistics.median(samples)
        rows[name].update(seconds_per_step=seconds, seconds_per_step_rounds=samples,
                          ratio_to_contacts_only=median_ratio(samples, per_step["contacts only"]),
                          days_for_9e6_steps=seconds * 9e6 / 86400)
        print(name, rows[name], flush=True)
    report = {"machine": machine(), "duration": args.duration, "repeats": args.repeats, "rounds": args.rounds,
              "rows": rows}
    (out / "multiple_time_step.json").write_text(json.dumps(report, indent=2))
    plot(rows, out / "multiple_time_step.png")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6))
    for prefix, precision in PRECISIONS.items():
        every = [rows[f"{prefix} K={k}"]["every"] for k in EVERY]
        label = f"P3M tol 1e-3, {precision}"
        left.loglog(every, [rows[f"{prefix} K={k}"]["energy_error"] for k in EVERY], "o-", label=label)
        right.loglog(every, [rows[f"{prefix} K={k}"]["seconds_per_step"] * 1e3 for k in EVERY], "o-", label=label)
    left.axhline(rows["direct K=1"]["energy_error"], color="gray", ls="--", label="direct, K = 1")
    left.set(xlabel="K (steps per long-range kick)", ylabel="max |E/E0 - 1|", title="elastic, N = 1000")
    left.legend()
    right.axhline(rows["contacts only"]["seconds_per_step"] * 1e3, color="gray", ls="--", label="contacts only")
    right.set(xlabel="K", ylabel="ms per step", title="N = 5832 (thesis size)")
    right.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    configure_cpu()
    main()
