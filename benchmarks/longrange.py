"""Speed against error of the long-range methods (issue 3's report, first part).

Configurations (:func:`configuration`): a periodic hard-sphere gas, the same between walls (the
open cube), and the thesis ring's Keplerian placement (flat HLC geometry, walls). For each N: the direct sum's time; HLC's time and its relative RMS and
99th-percentile force error against its exact cover (periodic: ``order="exact"``, the direct
sum over the images HLC covers; walls: the open direct sum, which full cover equals), for
levels H and H + 1, orders m and m+q,
both near-field variants and, periodic, with and without the background correction, whose
distance to the minimum-image direct sum is reported too. Medians over repeats after warm-up,
each time also as a ratio to the direct sum timed in the same process.

    python -m benchmarks.longrange [--sizes 1000 10000] [--repeats 3]
"""

import json

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.timing import arguments, machine, median_time
from granjax.forces.direct import pair_sum
from granjax.forces.hlc import HLC, choose_levels, compiled
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu

RADIUS = 5e-4  # the scenes' grains: a = 0.5 mm
VOLUME_FRACTION = 0.076
RING_RADIUS = 3.93e-4  # the thesis ring's grains
RING_OPTICAL_DEPTH = 0.3


def configuration(kind, number, seed=0):
    """(positions [N, 3], box, periodic, flat) of what the simulator runs, never uniform points.

    "periodic" and "open": a hard-sphere gas (non-overlapping spheres of a = 0.5 mm at
    nu = 0.076, :func:`granjax.initial.random_gas`) in a periodic cube or between walls.
    "ring": the thesis ring's Keplerian placement (:func:`granjax.initial.keplerian_ring`, grains
    of a = 0.393 mm, peak optical depth 0.3); the ring radius grows with N (R_0 w fixed by N and
    tau_0) so that the ring, to 6 widths, fits its box around the body, 4.8 mm high as the thesis's.
    """
    from granjax.boundary import Boundary
    from granjax.forces.central import CentralBody
    from granjax.initial import keplerian_ring, random_gas

    key = jax.random.PRNGKey(seed)
    if kind == "ring":
        # N pi a^2 = tau_0 2 pi R_0 sqrt(2 pi) w; R_0 >= 8 w keeps 6 widths clear of the body
        product = number * RING_RADIUS**2 / (2.0 * RING_OPTICAL_DEPTH * np.sqrt(2.0 * np.pi))
        ring_radius = max(0.09, np.sqrt(8.0 * product))
        width = product / ring_radius
        side = 2.0 * (ring_radius + 6.0 * width) * 1.05
        box = np.array([side, side, 0.0048])
        central = CentralBody(1.14e-10, 0.02, tuple(0.5 * box))
        positions, _ = keplerian_ring(key, jnp.full(number, RING_RADIUS), central, Boundary("walls", tuple(box)),
                                      ring_radius=ring_radius, width=width, thickness=RING_RADIUS, dispersion=0.0)
        return np.asarray(positions), box, False, True
    side = (number * 4 / 3 * np.pi * RADIUS**3 / VOLUME_FRACTION) ** (1 / 3)
    boundary = Boundary("periodic" if kind == "periodic" else "walls", (side,) * 3)
    positions = np.asarray(random_gas(key, jnp.full(number, RADIUS), boundary))
    return positions, np.full(3, side), kind == "periodic", False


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
            direct_fn = compiler.jit(lambda p: pair_sum(p, charges, 1.0, box=tuple(box), images=images))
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
    report = {"machine": machine(),
              "repeats": args.repeats, "rows": rows}
    (out / "longrange.json").write_text(json.dumps(report, indent=2))
    plot(rows, out / "longrange.png")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, NullFormatter, StrMethodFormatter

    fig, axes = plt.subplots(1, 3, figsize=(15, 5.5))
    for ax, kind in zip(axes, ("periodic", "open", "ring")):
        for row in rows:
            if row["config"] != kind or row["method"] != "hlc":
                continue
            marker = "o" if row["order"] == "m+q" else "s"
            ax.loglog(row["ratio_to_direct"], row["rms_error"], marker, alpha=0.7,
                      label=f"N={row['N']} H={row['levels']} {row['order']} {row['near_field']}"
                            + (" bg" if row.get("background") else ""))
        ax.set(xlabel="time / direct-sum time (same N)", ylabel="relative RMS force error vs exact cover", title=kind)
        # within one decade matplotlib labels every minor tick in full and the labels overlap
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(StrMethodFormatter("{x:g}"))
            axis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    configure_cpu()
    main()
