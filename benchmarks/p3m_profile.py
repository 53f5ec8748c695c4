"""Where the periodic P3M's time goes, as a run evaluates it (one core is the intended use).

For each N (the periodic hard-sphere gas of benchmarks/p3m_periodic.py, like charges) and
tolerance, the structure ``for_tolerance`` picks is evaluated as a run's step does: the
short-range pairs from the run's pair list (skin 0.1 r_c) and the check whether the list must
be rebuilt. One evaluation is traced with ``jax.profiler`` and each XLA kernel put in the phase
whose ``jax.named_scope`` it carries (granjax/forces/p3m.py):

* pair_list: the check whether some particle has left its skin (no rebuild in the timed calls);
* short_range: the erfc-screened pairs of the list;
* mesh_order: the sort by node and its inverse (meshes of 2^20 nodes or more only);
* weights: the clouds' weights and slopes; assignment: the charge clouds scattered onto the
  grid and folded; fft: both transforms and the kernel product; interpolation: the gather of
  the clouds' nodes and the contractions; self_terms: each particle's own cloud removed;
* rest: everything else (the sums of the two parts, the background terms).

The tracer adds a fixed cost to every kernel, so the shares are of the traced kernel time; the
wall time of an evaluation and the list's rebuild are timed untraced (medians after warm-up).

    python -m benchmarks.p3m_profile [--sizes 5832 10000 100000] [--tolerances 1e-2 1e-3 1e-4] [--repeats 5]
"""

import json

import jax
import jax.numpy as jnp

from benchmarks.p3m_periodic import gas
from benchmarks.timing import arguments, median_time, traced_phases, write_report
from granjax.forces.p3m import P3MTerm, compiled, for_tolerance
from granjax.registry import P3MSettings
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu, machine

PHASES = ("pair_list", "short_range", "mesh_order", "weights", "assignment", "fft", "interpolation", "self_terms")


def profile(number, tolerance, repeats):
    positions, charges, side = gas(number, mixed=False)
    structure, error = for_tolerance(positions, charges, 1.0, box=side, tolerance=tolerance, periodic=True)
    term = P3MTerm.for_structure(structure, P3MSettings(), positions[None], True)
    x, c = jnp.asarray(positions), jnp.asarray(charges)
    build, state = median_time(lambda: term.structure.pairs.pair_list(x), repeats)
    evaluate = compiler.jit(term.__call__)
    seconds, _ = median_time(lambda: evaluate(x, c, 1.0, state), repeats)
    by_phase, kernels = traced_phases(evaluate, (x, c, 1.0, state), PHASES, "rest", calls=repeats)
    total = sum(by_phase.values())
    s = term.structure
    return {"N": number, "tolerance": tolerance, "sampled_error": error, "order": s.order, "mesh": s.nodes[0],
            "cells": s.cells[0], "list_room": int(state.neighbours.shape[1]), "seconds": seconds,
            "list_build_seconds": build, "kernels": kernels,
            "traced_seconds": {phase: 1e-6 * by_phase[phase] for phase in (*PHASES, "rest")},
            "share": {phase: by_phase[phase] / total for phase in (*PHASES, "rest")}}


def main(argv=None):
    def extra(parser):
        parser.add_argument("--tolerances", type=float, nargs="+", default=[1e-2, 1e-3, 1e-4])

    args, out = arguments(__doc__, [5832, 10000, 100000], argv, extra=extra)
    rows = []
    for number in args.sizes:
        for tolerance in args.tolerances:
            rows.append(profile(number, tolerance, args.repeats))
            print(json.dumps(rows[-1]), flush=True)
            compiled.cache_clear()
    report = {"machine": {**machine(), "devices": len(jax.devices())}, "rows": rows}
    header = "| N | tolerance | ms | " + " | ".join((*PHASES, "rest")) + " | list build ms |"
    lines = [header, "|" + "---|" * (len(PHASES) + 5)]
    for r in rows:
        shares = " | ".join(f"{100 * r['share'][p]:.0f} %" for p in (*PHASES, "rest"))
        lines.append(f"| {r['N']} | {r['tolerance']:g} | {1e3 * r['seconds']:.1f} | {shares} | "
                     f"{1e3 * r['list_build_seconds']:.1f} |")
    write_report(out, "p3m_profile", report, lines)


if __name__ == "__main__":
    configure_cpu()
    main()
