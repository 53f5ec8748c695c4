"""Speed against error of P3M, the accuracy-controlled method, beside the direct sum (issue 3).

For a homogeneous open cube (walls, nu = 0.076) and a thin ring (flat walled box) at each N:
the direct sum's time per force evaluation; P3M's at tolerances 1e-2 and 1e-3 (the parameters
it chose, the time to choose them, its time per evaluation and its ratio to the direct sum
timed in the same process), its relative RMS and 99th-percentile force error against the
direct sum (all targets up to ``--full-up-to``, 2048 sampled targets above; the scale is the
RMS force over all particles either way), the net force over
the RMS force (P3M is not pairwise antisymmetric) and the fitted exponent of time against N.

    python -m benchmarks.p3m [--sizes 1000 10000 100000] [--repeats 3]
"""

import json
import time

import jax.numpy as jnp
import numpy as np

from benchmarks.longrange import configuration
from benchmarks.timing import arguments, median_time
from granjax.forces.direct import direct_on, pair_sum
from granjax.forces.p3m import compiled, for_tolerance
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu, machine

TOLERANCES = (1e-2, 1e-3)


def errors(force, targets, reference):
    """Relative RMS and 99th-percentile force error on ``targets``, over the RMS force of all particles
    (a sample's own RMS force is dominated by the few particles it happens to catch with a close
    partner; see :func:`granjax.forces.p3m.sampled_error`)."""
    diff = np.linalg.norm(force[targets] - reference, axis=1)
    scale = np.sqrt(np.mean(np.sum(force**2, axis=1)))
    return float(np.sqrt(np.mean(diff**2)) / scale), float(np.percentile(diff, 99) / scale)


def chosen(positions, charges, box, tolerance, precision="float64"):
    """(P3M structure, its sampled error, seconds the parameter search took) for ``tolerance``."""
    start = time.perf_counter()
    structure, sampled = for_tolerance(np.asarray(positions), np.asarray(charges), 1.0, box=box, tolerance=tolerance,
                                       precision=precision)
    return structure, sampled, time.perf_counter() - start


def main(argv=None):
    args, out = arguments(__doc__, [1000, 3000, 10000, 30000, 100000], argv, extra=lambda parser: parser.add_argument(
        "--full-up-to", type=int, default=10000, help="largest N whose error uses every target"))
    rows = []
    for kind in ("open", "ring"):
        for number in args.sizes:
            positions, box, _, _ = configuration(kind, number)
            positions = jnp.asarray(positions)
            charges = jnp.ones(number)
            direct_fn = compiler.jit(lambda p: pair_sum(p, charges, 1.0, box=tuple(box), images="open")[0])
            repeats = args.repeats if number <= args.full_up_to else 1
            direct_time, direct_force = median_time(lambda: direct_fn(positions), repeats)
            if number <= args.full_up_to:
                targets, reference = np.arange(number), np.asarray(direct_force)
            else:
                targets = np.sort(np.random.default_rng(1).choice(number, 2048, replace=False))
                reference = np.asarray(direct_on(jnp.asarray(targets), positions, charges, 1.0))
            rows.append({"config": kind, "N": number, "method": "direct", "seconds": direct_time, "ratio_to_direct": 1.0})
            print(json.dumps(rows[-1]), flush=True)
            for tolerance in TOLERANCES:
                try:
                    structure, sampled, setup = chosen(positions, charges, box, tolerance)
                except ValueError as error:  # the tolerance is out of P3M's reach here: say so, go on
                    rows.append({"config": kind, "N": number, "method": "p3m", "tolerance": tolerance,
                                 "unreachable": str(error)})
                    print(json.dumps(rows[-1]), flush=True)
                    continue
                fn = compiled(structure)
                seconds, result = median_time(lambda: fn(positions, charges, 1.0), args.repeats)
                force = np.asarray(result[0])
                rms, p99 = errors(force, targets, reference)
                row = {"config": kind, "N": number, "method": "p3m", "tolerance": tolerance, "seconds": seconds,
                       "ratio_to_direct": seconds / direct_time, "rms_error": rms, "p99_error": p99,
                       "sampled_error_at_setup": sampled, "setup_seconds": setup,
                       "split_over_spacing": structure.split / structure.spacing,
                       "cutoff_over_split": structure.cutoff / structure.split, "fft_shape": structure.fft_shape,
                       "cells": structure.cells, "capacity": structure.capacity,
                       "net_force_over_rms": float(np.linalg.norm(force.sum(0)) / np.sqrt(np.mean(np.sum(force**2, 1))))}
                rows.append(row)
                print(json.dumps(row), flush=True)
    report = {"machine": machine(),
              "repeats": args.repeats, "rows": rows, "scaling": scaling(rows), "crossover": crossover(rows)}
    (out / "p3m.json").write_text(json.dumps(report, indent=2))
    plot(rows, out / "p3m.png")
    print(json.dumps({"scaling": report["scaling"], "crossover": report["crossover"]}, indent=1))


def _series(rows, kind, method, tolerance=None):
    chosen = [r for r in rows if r["config"] == kind and r["method"] == method and r.get("tolerance") == tolerance
              and "seconds" in r]
    return np.array([r["N"] for r in chosen]), np.array([r["seconds"] for r in chosen])


def scaling(rows):
    """Fitted exponent of time against N (log-log least squares) per configuration and method."""
    fits = {}
    for kind in ("open", "ring"):
        for method, tolerance in [("direct", None)] + [("p3m", t) for t in TOLERANCES]:
            n, t = _series(rows, kind, method, tolerance)
            if len(n) >= 2:
                fits[f"{kind} {method}" + (f" {tolerance:g}" if tolerance else "")] = float(np.polyfit(np.log(n), np.log(t), 1)[0])
    return fits


def crossover(rows):
    """Smallest measured N at which P3M is faster than the direct sum, per configuration and tolerance."""
    found = {}
    for kind in ("open", "ring"):
        for tolerance in TOLERANCES:
            faster = [r["N"] for r in rows if r["config"] == kind and r.get("tolerance") == tolerance
                      and r.get("ratio_to_direct", 1.0) < 1]
            found[f"{kind} {tolerance:g}"] = min(faster) if faster else None
    return found


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, kind in zip(axes, ("open", "ring")):
        for method, tolerance, style in (("direct", None, "k-o"), ("p3m", 1e-2, "b-s"), ("p3m", 1e-3, "r-^")):
            n, t = _series(rows, kind, method, tolerance)
            label = "direct" if method == "direct" else f"P3M tol {tolerance:g}"
            ax.loglog(n, t, style, label=label)
        ax.set(xlabel="N", ylabel="seconds per force evaluation", title=f"{kind} (2-core CPU, float64)")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    configure_cpu()
    main()
