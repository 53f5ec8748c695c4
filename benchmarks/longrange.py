"""Speed against error of the long-range methods (issue 3's report, first part).

Configurations: a homogeneous periodic gas, a homogeneous open cube (walls), a thin ring (flat
HLC geometry, walls). For each N: the direct sum's time; HLC's time and its relative RMS and
99th-percentile force error against its exact cover (periodic: ``order="exact"``, the direct
sum over the images HLC covers; walls: the open direct sum, which full cover equals), for
levels H and H + 1, orders m and m+q,
both near-field variants and, periodic, with and without the background correction, whose
distance to the minimum-image direct sum is reported too. Medians over repeats after warm-up,
each time also as a ratio to the direct sum timed in the same process.

    python -m benchmarks.longrange [--sizes 1000 10000] [--repeats 3]
"""

import json
import os
import platform

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.timing import arguments, median_time
from granjax.forces.direct import pair_sum
from granjax.forces.hlc import HLC, choose_levels, compiled


def configuration(kind, number, seed=0):
    rng = np.random.default_rng(seed)
    if kind == "ring":
        box = np.array([0.2, 0.2, 0.004])
        radius = 0.09 + 0.01 * rng.standard_normal(number)
        angle = rng.uniform(0, 2 * np.pi, number)
        z = 0.002 + 0.0005 * rng.uniform(-1, 1, number)
        positions = np.stack([0.1 + radius * np.cos(angle), 0.1 + radius * np.sin(angle), z], axis=1)
        return np.clip(positions, 0, box * (1 - 1e-12)), box, False, True
    side = (number * 4 / 3 * np.pi * 5e-4**3 / 0.076) ** (1 / 3)
    return rng.uniform(0, side, (number, 3)), np.full(3, side), kind == "periodic", False


def timed(fn, repeats):
    return median_time(fn, repeats)[0]


def errors(force, reference):
    diff = np.linalg.norm(np.asarray(force) - reference, axis=1)
    scale = np.sqrt(np.mean(np.sum(reference**2, axis=1)))
    return float(np.sqrt(np.mean(diff**2)) / scale), float(np.percentile(diff, 99) / scale)


def main(argv=None):
    args, out = arguments(__doc__, [1000, 10000], argv)
    rows = []
    for kind in ("periodic", "open", "ring"):
        for number in args.sizes:
            positions, box, periodic, flat = configuration(kind, number)
            positions = jnp.asarray(positions)
            charges = jnp.ones(number)
            images = "minimum_image" if periodic else "open"
            direct_fn = jax.jit(lambda p: pair_sum(p, charges, 1.0, box=tuple(box), images=images))
            direct_time = timed(lambda: direct_fn(positions), args.repeats)
            direct_force = np.asarray(direct_fn(positions)[0])
            rows.append({"config": kind, "N": number, "method": "direct", "seconds": direct_time, "ratio_to_direct": 1.0})
            print(json.dumps(rows[-1]), flush=True)
            base = choose_levels(number, flat)
            for levels in (base, base + 1):
                width = np.min(box[:2] if flat else box) / 3**levels
                if width < 1e-3:
                    continue
                for background in ((True, False) if periodic else (False,)):
                    probe = HLC(tuple(box), levels, periodic, capacity=1, background=background, flat=flat)
                    capacity = int(probe.cell_table(positions)[1]) + 1
                    if periodic:  # the images HLC covers (its exact mode); with walls that is the open sum
                        exact_structure = HLC(tuple(box), levels, periodic, capacity=capacity, order="exact",
                                              background=background, flat=flat)
                        reference = np.asarray(compiled(exact_structure)(positions, charges, 1.0)[0])
                    else:
                        reference = direct_force
                    for order in ("m", "m+q"):
                        for near_field in ("sphere", "cells"):
                            structure = HLC(tuple(box), levels, periodic, capacity=capacity, order=order,
                                            near_field=near_field, background=background, flat=flat)
                            fn = compiled(structure)
                            seconds = timed(lambda: fn(positions, charges, 1.0), args.repeats)
                            force = fn(positions, charges, 1.0)[0]
                            rms, p99 = errors(force, reference)
                            row = {"config": kind, "N": number, "method": "hlc", "levels": levels, "order": order,
                                   "near_field": near_field, "background": background, "seconds": seconds,
                                   "ratio_to_direct": seconds / direct_time, "rms_error": rms, "p99_error": p99,
                                   "net_force_over_rms": float(np.linalg.norm(np.sum(np.asarray(force), 0))
                                                               / np.sqrt(np.mean(np.sum(np.asarray(force) ** 2, 1))))}
                            if periodic:
                                row["rms_vs_minimum_image"] = errors(force, direct_force)[0]
                                row["exact_cover_vs_minimum_image"] = errors(reference, direct_force)[0]
                            rows.append(row)
                            print(json.dumps(row), flush=True)
    report = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "jax": jax.__version__},
              "repeats": args.repeats, "rows": rows}
    (out / "longrange.json").write_text(json.dumps(report, indent=2))
    plot(rows, out / "longrange.png")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for ax, kind in zip(axes, ("periodic", "open", "ring")):
        for row in rows:
            if row["config"] != kind or row["method"] != "hlc":
                continue
            marker = "o" if row["order"] == "m+q" else "s"
            ax.loglog(row["ratio_to_direct"], row["rms_error"], marker, alpha=0.7,
                      label=f"N={row['N']} H={row['levels']} {row['order']} {row['near_field']}"
                            + (" bg" if row.get("background") else ""))
        ax.set(xlabel="time / direct-sum time (same N)", ylabel="relative RMS force error vs exact cover", title=kind)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
