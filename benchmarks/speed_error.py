"""Speed against error of every long-range method on the same configurations (issue 3's report).

Three configurations of what the simulator runs (``benchmarks.longrange.configuration``): a
periodic hard-sphere gas at nu = 0.076, the same gas between walls (the open cube) and the
thesis ring's Keplerian placement, each at N = 1e3, 1e4, 1e5 with equal charges. For each:

- the direct sum, timed in the same process: the baseline of every ratio, and (open, ring) the
  exact reference of every error; periodic, the minimum-image sum;
- HLC at its default levels (<= 10 particles per cell), orders m and m+q, near field "cells"
  (the faster variant, see ``benchmarks/longrange.py`` for the sphere and level variants);
- open and ring: P3M at tolerances 1e-2 and 1e-3 in float64 and float32 (each with the seconds
  its parameter search took; the float32 structure is itself checked against the tolerance)
  and the peer codes fmm3dpy (eps 1e-2, 1e-3, 1e-6) and pytreegrav (theta 0.5, 0.7, 1.0, the
  monopole and the quadrupole tree, both cores), from the optional ``peers`` extra;
- periodic: the true periodic sum (Ewald/PME at its default mesh) timed, and, up to N = 1e4, a
  PME reference at refinement 2 (6e-6 from an independent Ewald sum, tests/test_pme.py) from
  which the minimum image, the spherical cut-off (eq 3.17), the shifted form (eq 3.18), HLC and
  PME itself are measured (``*_vs_periodic_sum``); at N = 1e5 HLC is measured against the
  minimum image only, and PME is not run.

Errors: relative RMS and 99th-percentile force error over the RMS reference force. Medians
over ``--repeats`` after a warm-up call; at N = 1e5 the direct sum is one call (compiled ahead
of time, so that its one call of minutes is not also its compilation). The fitted exponent of time against N is
reported per method. Writes ``speed_error.json`` and ``speed_error.png``.

    python -m benchmarks.speed_error [--sizes 1000 10000 100000] [--repeats 3]
"""

import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.longrange import configuration
from benchmarks.p3m import chosen
from benchmarks.timing import arguments, machine, median_time
from granjax.forces.direct import pair_sum
from granjax.forces.hlc import HLC, choose_levels
from granjax.forces.hlc import compiled as hlc_compiled
from granjax.forces.p3m import compiled as p3m_compiled
from granjax.forces.pme import PME, pme_sum
from granjax.forces.pme import compiled as pme_compiled
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu

TOLERANCES = (1e-2, 1e-3)
PRECISIONS = ("float64", "float32")  # P3M's, each checked against the float64 exact sum
FMM_EPS = (1e-2, 1e-3, 1e-6)
TREE_THETA = (0.5, 0.7, 1.0)
PME_REFERENCE_UP_TO = 10_000


def errors(force, reference):
    """(relative RMS, relative 99th-percentile) force error against ``reference`` [N, 3]."""
    diff = np.linalg.norm(np.asarray(force) - reference, axis=1)
    scale = np.sqrt(np.mean(np.sum(reference**2, axis=1)))
    return float(np.sqrt(np.mean(diff**2)) / scale), float(np.percentile(diff, 99) / scale)


def peer_methods(positions, charges):
    """name -> (parameters, callable returning forces [N, 3] for strength 1) of the installed peers.

    Both compute sums of c_j / r: fmm3dpy's Laplace kernel is c_j / (4 pi r), so our force
    k c_i grad_i sum_j c_j / r is 4 pi c_i times its gradient; pytreegrav's acceleration with
    G = 1 is -sum_j c_j (x_i - x_j) / r^3, our force per unit c_i at k = 1.
    """
    methods = {}
    points = np.array(positions)  # writable copies: pytreegrav writes into its inputs
    c = np.array(charges)
    try:
        import fmm3dpy
    except ImportError:
        print("fmm3dpy not installed (pip install -e '.[peers]'): skipped", flush=True)
    else:
        sources = np.ascontiguousarray(points.T)
        for eps in FMM_EPS:
            methods[f"fmm3dpy eps={eps:g}"] = (
                {"eps": eps}, lambda eps=eps: 4 * np.pi * c[:, None] * fmm3dpy.lfmm3d(
                    eps=eps, sources=sources, charges=c, pg=2).grad.T)
    try:
        import pytreegrav
    except ImportError:
        print("pytreegrav not installed (pip install -e '.[peers]'): skipped", flush=True)
    else:
        for theta in TREE_THETA:
            for quadrupole in (False, True):
                methods[f"pytreegrav theta={theta:g}" + (" quadrupole" if quadrupole else "")] = (
                    {"theta": theta, "quadrupole": quadrupole}, lambda theta=theta, quadrupole=quadrupole:
                    c[:, None] * pytreegrav.Accel(points, c, G=1.0, theta=theta, method="tree", parallel=True,
                                                  quadrupole=quadrupole))
    return methods


def _single_call(compiled, positions):
    start = time.perf_counter()
    force = jax.block_until_ready(compiled(positions))
    return time.perf_counter() - start, np.asarray(force)


def _measure(fn, repeats):
    seconds, result = median_time(fn, repeats)
    return seconds, np.asarray(result[0] if isinstance(result, tuple) else result)


def main(argv=None):
    args, out = arguments(__doc__, [1000, 10000, 100000], argv, extra=lambda parser: parser.add_argument(
        "--configs", nargs="+", default=["periodic", "open", "ring"]))
    rows = []

    def record(row):
        rows.append(row)
        print(json.dumps(row), flush=True)

    for kind in args.configs:
        for number in args.sizes:
            positions, box, periodic, flat = configuration(kind, number)
            positions = jnp.asarray(positions)
            charges = jnp.ones(number)
            repeats = args.repeats  # the O(N^2) direct sum alone is one call at N = 1e5 (below)
            base = {"config": kind, "N": number}

            def add(method, seconds, force, reference, **extra):
                row = {**base, "method": method, "seconds": seconds, "ratio_to_direct": seconds / direct_time, **extra}
                for name, ref in reference.items():
                    row[f"rms_error{name}"], row[f"p99_error{name}"] = errors(force, ref)
                record(row)

            images = "minimum_image" if periodic else "open"
            direct_fn = compiler.jit(lambda p, images=images: pair_sum(p, charges, 1.0, box=tuple(box), images=images)[0])
            if number < 100_000:
                direct_time, direct_force = _measure(lambda: direct_fn(positions), repeats)
            else:  # one O(N^2) call is minutes here: compile ahead of time and time that one call
                direct_time, direct_force = _single_call(direct_fn.lower(positions).compile(), positions)
            reference = {"": direct_force}
            if periodic and number <= PME_REFERENCE_UP_TO:
                reference["_vs_periodic_sum"] = np.asarray(pme_sum(positions, charges, 1.0, box=box, refinement=2)[0])
            add("direct minimum image" if periodic else "direct", direct_time, direct_force,
                {name: ref for name, ref in reference.items() if name})
            if periodic and number <= PME_REFERENCE_UP_TO:
                for images_kind, label in (("sphere", "direct cut-off sphere (eq 3.17)"),
                                           ("shifted", "direct shifted cut-off (eq 3.18)")):
                    fn = compiler.jit(lambda p, i=images_kind: pair_sum(p, charges, 1.0, box=tuple(box), images=i)[0])
                    add(label, *_measure(lambda: fn(positions), repeats), reference)
                pme_fn = pme_compiled(PME.for_positions(positions, box))
                add("pme", *_measure(lambda: pme_fn(positions, charges, 1.0)[0], repeats), reference)

            levels = choose_levels(number, flat)
            probe = HLC(tuple(box), levels, periodic, capacity=1, flat=flat)
            capacity = int(probe.cell_table(positions)[1]) + 1
            for order in ("m", "m+q"):
                structure = HLC(tuple(box), levels, periodic, capacity=capacity, order=order,
                                           near_field="cells", flat=flat)
                fn = hlc_compiled(structure)
                seconds, force = _measure(lambda: fn(positions, charges, 1.0), repeats)
                add(f"hlc {order}", seconds, force, reference, levels=levels)

            if periodic:
                continue
            for tolerance in TOLERANCES:
                for precision in PRECISIONS:
                    method = f"p3m tol={tolerance:g}" + ("" if precision == "float64" else f" {precision}")
                    try:
                        structure, _, setup = chosen(positions, charges, box, tolerance, precision)
                    except ValueError as error:  # the tolerance is out of P3M's reach here: say so, go on
                        record({**base, "method": method, "unreachable": str(error)})
                        continue
                    fn = p3m_compiled(structure)
                    seconds, force = _measure(lambda: fn(positions, charges, 1.0), repeats)
                    add(method, seconds, force, reference, setup_seconds=setup)
            for name, (parameters, fn) in peer_methods(positions, charges).items():
                seconds, force = _measure(fn, repeats)
                add(name, seconds, force, reference, **parameters)

    report = {"machine": {**machine(), "peers": _peer_versions()},
              "repeats": args.repeats, "rows": rows, "scaling": scaling(rows)}
    (out / "speed_error.json").write_text(json.dumps(report, indent=2))
    plot(rows, out / "speed_error.png")
    print(json.dumps(report["scaling"], indent=1))


def _peer_versions():
    from importlib import metadata

    versions = {}
    for name in ("fmm3dpy", "pytreegrav"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def scaling(rows):
    """Fitted exponent of time against N (log-log least squares) per configuration and method."""
    fits = {}
    for key in sorted({(r["config"], r["method"]) for r in rows if "seconds" in r}):
        chosen = [r for r in rows if (r["config"], r["method"]) == key and "seconds" in r]
        if len(chosen) >= 2:
            n = np.log([r["N"] for r in chosen])
            fits[" ".join(key)] = float(np.polyfit(n, np.log([r["seconds"] for r in chosen]), 1)[0])
    return fits


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    configs = list(dict.fromkeys(r["config"] for r in rows))
    sizes = sorted({r["N"] for r in rows})
    markers = dict(zip(sizes, "os^D"))
    fig, axes = plt.subplots(1, len(configs), figsize=(5.5 * len(configs), 4.8), squeeze=False)
    for ax, kind in zip(axes[0], configs):
        error = "rms_error_vs_periodic_sum" if kind == "periodic" else "rms_error"
        chosen = [r for r in rows if r["config"] == kind and error in r]
        methods = list(dict.fromkeys(r["method"] for r in chosen))
        colours = dict(zip(methods, plt.cm.tab20(np.linspace(0, 1, max(len(methods), 2)))))
        for r in chosen:
            ax.loglog(r["seconds"], r[error], markers[r["N"]], color=colours[r["method"]], alpha=0.85)
        for r in rows:
            if r["config"] == kind and r.get("ratio_to_direct") == 1.0:
                ax.axvline(r["seconds"], color="k", lw=0.6, ls=":")
        for method in methods:
            ax.plot([], [], "s", color=colours[method], label=method)
        for number in sizes:
            ax.plot([], [], markers[number], color="grey", label=f"N = {number:g}")
        reference = f"periodic sum (PME, N <= {PME_REFERENCE_UP_TO:g})" if kind == "periodic" else "direct sum"
        ax.set(xlabel="seconds per force evaluation (dotted: direct sum)",
               ylabel=f"relative RMS force error vs {reference}", title=f"{kind} (2-core CPU, float64)")
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    configure_cpu()
    main()
