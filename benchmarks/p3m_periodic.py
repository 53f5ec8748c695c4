"""Periodic P3M: where its error table comes from, and its speed against error beside PME and direct.

Configurations are what the simulator runs: hard-sphere gases (non-overlapping spheres of
a = 0.5 mm at nu = 0.076 in a periodic cube), like charges (the gravity and charged-powder
scenes: the net force is a small residue of the neutralised sum) and mixed charges.

* ``settings``: for each (order, a = r_s/h, kappa = r_c/r_s) and a range of short-range cells
  per axis, the relative RMS force error over all particles against the Ewald sum
  (:func:`granjax.forces.ewald.ewald_on`, converged to 1e-9) at N = 1000 and 5832.
  :data:`granjax.forces.p3m.PERIODIC_SETTINGS` lists the worst of these per setting.
* ``speed``: at each N, seconds per force evaluation of the minimum-image direct sum (the
  baseline, timed in the same process), PME (:func:`granjax.forces.pme`) and P3M at tolerances
  1e-2, 1e-3, 1e-4 (the structure ``for_tolerance`` chose), each with its error against the
  Ewald sum on 1024 sampled targets over the RMS force of all particles. ``p3m tol=... pair
  list`` is the same structure as a run evaluates it: the short range reads the run's pair list
  (skin 0.1 r_c) and the call includes the check whether the list must be rebuilt; the list's
  build (``list_build_seconds``) comes every few tens of steps in a run and is not in the time.
  With ``--lammps``, LAMMPS's PPPM beside them at each tolerance, on ``--lammps-ranks`` MPI
  ranks: of a grid of real-space cutoffs and PPPM accuracy settings, the fastest whose measured
  error meets the tolerance. LAMMPS's atoms do not move, so it too reads one neighbour list,
  built before the timed runs. That setting is then timed against the pair-list row in
  ``--rounds`` rounds, one right after the other (``interleaved_with_pair_list``: the seconds of
  each round and the median ratio), since this host's speed flips by up to 2x within minutes.

Equal cores: run the whole benchmark under ``taskset -c 0`` (JAX then has one CPU device and
LAMMPS one rank), or on two cores with ``--lammps-ranks 2``.

    python -m benchmarks.p3m_periodic [--sizes 5832 10000 100000] [--repeats 3] [--skip-settings] [--lammps]
                                      [--lammps-ranks 1] [--rounds 3]
"""

import dataclasses
import json
import statistics

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.timing import arguments, machine, median_time
from granjax.boundary import Boundary
from granjax.forces.direct import pair_sum
from granjax.forces.ewald import ewald_on
from granjax.forces.p3m import P3M, PERIODIC_SETTINGS, P3MTerm, compiled, for_tolerance
from granjax.forces.pme import PME
from granjax.forces.pme import compiled as pme_compiled
from granjax.initial import box_side, random_gas
from granjax.registry import P3MSettings
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu

TOLERANCES = (1e-2, 1e-3, 1e-4)
LAMMPS_CUTOFFS = (2.5, 3.5, 5.0)  # real-space cut-offs in mean spacings box / N^(1/3)
TSC_SETTINGS = ((3, 1.0, 5.0), (3, 2.0, 6.0), (3, 3.0, 6.0))


def gas(number, mixed, seed=0):
    """(positions, charges, box edge) of a periodic hard-sphere gas at nu = 0.076."""
    side = box_side(number, 5e-4, 0.076)
    positions = np.asarray(random_gas(jax.random.PRNGKey(seed), jnp.full(number, 5e-4), Boundary("periodic", (side,) * 3)))
    rng = np.random.default_rng(seed)
    charges = rng.choice([-1.0, 1.0], number) if mixed else np.ones(number)
    return positions, charges, side


def relative_error(force, targets, reference):
    force = np.asarray(force)
    return float(np.sqrt(np.mean(np.sum((force[targets] - reference) ** 2, axis=1)) / np.mean(np.sum(force**2, axis=1))))


def settings_map(sizes=(1000, 5832), cells=(3, 5, 8, 12)):
    rows = []
    for number in sizes:
        for mixed in (False, True):
            positions, charges, side = gas(number, mixed)
            targets = np.arange(number)
            exact = np.asarray(ewald_on(jnp.asarray(targets), positions, charges, 1.0, box=side))
            for order, a, kappa, *_ in PERIODIC_SETTINGS + TSC_SETTINGS:
                for count in cells:
                    cutoff = side / count * (1 - 1e-9)
                    trial = P3M((side,) * 3, cutoff / kappa / a, cutoff / kappa, cutoff, capacity=1, periodic=True, order=order)
                    if np.prod(trial.fft_shape) > 2**23:
                        continue
                    structure = dataclasses.replace(trial, capacity=trial.pairs.occupancy(positions))
                    force = compiled(structure)(jnp.asarray(positions), jnp.asarray(charges), 1.0)[0]
                    rows.append({"N": number, "mixed": mixed, "order": order, "a": a, "kappa": kappa, "cells": count,
                                 "mesh": structure.fft_shape[0], "error": relative_error(force, targets, exact)})
                    print(json.dumps(rows[-1]), flush=True)
            compiled.cache_clear()
    return rows


def lammps_rows(positions, charges, side, targets, exact, baseline, ranks):
    """LAMMPS PPPM at each tolerance: for each cutoff, the accuracy setting is lowered from the
    tolerance until the measured error meets it; the fastest of those is reported."""
    from benchmarks.lammps_peer import pppm_forces

    rows = {}
    for tolerance in TOLERANCES:
        best = None
        for spacings in LAMMPS_CUTOFFS:
            cutoff = spacings * side / len(positions) ** (1.0 / 3.0)
            for accuracy in tolerance * np.array([1.0, 0.3, 0.1, 0.03, 0.01]):
                seconds, force = pppm_forces(positions, charges, box=side, cutoff=cutoff,
                                             accuracy=float(accuracy), evaluations=3, ranks=ranks)
                error = relative_error(force, targets, exact)
                if error <= tolerance:
                    if best is None or seconds < best["seconds"]:
                        best = {"seconds": seconds, "ratio_to_direct": seconds / baseline, "error": error,
                                "cutoff_in_spacings": spacings, "accuracy": float(accuracy)}
                    break
        rows[f"lammps pppm tol={tolerance:g}"] = best
    return rows


def with_pair_list(structure, positions, x, c, repeats):
    """(seconds per evaluation as a run step makes it, forces, seconds to build the list, the
    evaluation as a call for :func:`interleaved`)."""
    term = P3MTerm.for_structure(structure, P3MSettings(), positions[None], True)
    build, state = median_time(lambda: term.structure.pairs.pair_list(x), repeats)
    evaluate = compiler.jit(term.__call__)
    call = lambda: evaluate(x, c, 1.0, state)  # noqa: E731
    seconds, result = median_time(call, repeats)
    return seconds, result[0], build, call


def interleaved(ours, lammps, repeats, rounds):
    """LAMMPS's time over ours in ``rounds`` rounds that time one right after the other (this
    host's speed flips by up to 2x within minutes): the per-round seconds and the median ratio."""
    samples = [(median_time(ours, repeats)[0], lammps()) for _ in range(rounds)]
    ratios = sorted(theirs / mine for mine, theirs in samples)
    return {"granjax_seconds": [mine for mine, _ in samples], "lammps_seconds": [theirs for _, theirs in samples],
            "ratio_median": statistics.median(ratios), "ratio_range": [ratios[0], ratios[-1]]}


def speed(sizes, repeats, lammps=False, ranks=1, rounds=3):
    rows = []
    for number in sizes:
        positions, charges, side = gas(number, mixed=False)
        x, c = jnp.asarray(positions), jnp.asarray(charges)
        targets = np.sort(np.random.default_rng(1).choice(number, 1024, replace=False))
        exact = np.asarray(ewald_on(jnp.asarray(targets), positions, charges, 1.0, box=side))
        direct = compiler.jit(lambda x: pair_sum(x, c, 1.0, box=(side,) * 3, images="minimum_image")[0])
        baseline, force = median_time(lambda: direct(x), repeats)
        row = {"N": number, "direct": {"seconds": baseline, "error": relative_error(force, targets, exact)}}
        pme = PME.for_positions(positions, side)
        seconds, (force, *_) = median_time(lambda: pme_compiled(pme)(x, c, 1.0), repeats)
        runs = {}  # tolerance -> the pair-list evaluation, for the interleaved rounds against LAMMPS
        row["pme"] = {"seconds": seconds, "ratio_to_direct": seconds / baseline,
                      "error": relative_error(force, targets, exact), "cells": pme.cells, "mesh": pme.points,
                      "capacity": pme.capacity}
        for tolerance in TOLERANCES:
            structure, sampled = for_tolerance(positions, charges, 1.0, box=side, tolerance=tolerance, periodic=True)
            evaluate = compiled(structure)
            seconds, result = median_time(lambda: evaluate(x, c, 1.0), repeats)
            row[f"p3m tol={tolerance:g}"] = {
                "seconds": seconds, "ratio_to_direct": seconds / baseline, "sampled_error": sampled,
                "error": relative_error(result[0], targets, exact), "order": structure.order,
                "cells": structure.cells[0], "mesh": structure.fft_shape[0], "capacity": structure.capacity}
            seconds, force, build, runs[tolerance] = with_pair_list(structure, positions, x, c, repeats)
            row[f"p3m tol={tolerance:g} pair list"] = {
                "seconds": seconds, "ratio_to_direct": seconds / baseline, "error": relative_error(force, targets, exact),
                "list_build_seconds": build}
        if lammps:
            from benchmarks.lammps_peer import pppm_forces

            # LAMMPS's coul/long repels like charges: its forces are those of k = -1, ours of k = 1 negated
            row.update(lammps_rows(positions, charges, side, targets, -exact, baseline, ranks))
            for tolerance in TOLERANCES:
                best = row[f"lammps pppm tol={tolerance:g}"]
                if best is not None:
                    cutoff = best["cutoff_in_spacings"] * side / number ** (1.0 / 3.0)
                    best["interleaved_with_pair_list"] = interleaved(
                        runs[tolerance], lambda: pppm_forces(positions, charges, box=side, cutoff=cutoff,
                                                             accuracy=best["accuracy"], evaluations=3, ranks=ranks)[0],
                        repeats, rounds)
        rows.append(row)
        print(json.dumps(row), flush=True)
        compiled.cache_clear()
    return rows


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    kinds = (("granjax, one evaluation", "o-", lambda k: k.startswith("p3m") and not k.endswith("pair list")),
             ("granjax, run step (pair list)", "d-.", lambda k: k.startswith("p3m") and k.endswith("pair list")),
             ("LAMMPS PPPM", "s--", lambda k: k.startswith("lammps")))
    for index, row in enumerate(rows):
        for label, marker, chosen in kinds:
            names = [k for k in row if chosen(k) and row[k]]
            if not names:
                continue
            ax.plot([row[k]["ratio_to_direct"] for k in names], [row[k]["error"] for k in names], marker,
                    color=f"C{index}", label=f"{label}, N = {row['N']}")
            for k in names:
                ax.annotate(k.split("tol=")[1].split()[0], (row[k]["ratio_to_direct"], row[k]["error"]), fontsize=7)
    ax.set(xscale="log", yscale="log", xlabel="time / minimum-image direct sum (same process)",
           ylabel="relative RMS force error vs Ewald", title="periodic hard-sphere gas, nu = 0.076")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None):
    def extra(parser):
        parser.add_argument("--skip-settings", action="store_true")
        parser.add_argument("--lammps", action="store_true", help="LAMMPS PPPM beside (needs the peers extra)")
        parser.add_argument("--lammps-ranks", type=int, default=1, help="MPI ranks LAMMPS runs on (as many as our cores)")
        parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds of granjax against LAMMPS")

    args, out = arguments(__doc__, [5832, 10000], argv, extra=extra)
    report = {"machine": {**machine(), "devices": len(jax.devices())}, "lammps_ranks": args.lammps_ranks}
    if not args.skip_settings:
        report["settings"] = settings_map()
    report["speed"] = speed(args.sizes, args.repeats, lammps=args.lammps, ranks=args.lammps_ranks, rounds=args.rounds)
    (out / "p3m_periodic.json").write_text(json.dumps(report, indent=2))
    plot(report["speed"], out / "p3m_periodic.png")


if __name__ == "__main__":
    configure_cpu()
    main()
