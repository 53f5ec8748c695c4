"""Arrhenius plots at four densities: alpha(nu) of eq 4.21 from cooling runs (thesis Fig 4.11, Table 4.1).

For each nu in {0.010, 0.038, 0.076, 0.152}: the repulsive cooling run of
``experiments.repulsive_cooling`` (r = 0.85, minimum-image direct sum) with three members, x(0)
= 0 and the thesis's c_b = 2e8 and 2e9 equivalents. Per window of equal collision count,
ln(I/I0) against x = E_b/(m T_g); I0 is the x = 0 member's measured dissipation rate over Haff's at
the same temperature, so the soft-contact offset of the Enskog rate cancels. alpha is the weighted
slope through the origin over x <= 10 (sigma(ln I) = sqrt(2/C) per window).

    python -m experiments.arrhenius [--quick] [--out experiments/out/arrhenius]

Full: N = 1000 (the thesis's), ten Haff times, the thesis's m T_g(0) = 1e-10 J; the direct sum is
kicked every K steps with K chosen by granjax (``long_range.every = 0``, the rule of
:mod:`granjax.scenes.choice`: K = 50 here, whose energy error is stated in the summary).
Quick: N = 216, three Haff times, f0 t_c = 0.03 (overlaps reach ~0.2 a at nu = 0.010), K by the
same rule (2, 10, 25 and 50 at the four densities: the hot start's speed shortens the step).
``--densities`` runs a subset (CI runs the quick mode at nu = 0.152 alone).
"""

import json
import pathlib
import time

import h5py
import numpy as np

from experiments.common import (
    densities_option, machine_line, main_for, save_figure, stamp_machine, with_outer_step, write_results
)
from experiments.repulsive_cooling import analyse, setup, simulate_cooling
from granjax import theory
from granjax.runtime.host import configure_cpu, machine
from granjax.studies import fitting

DENSITIES = (0.010, 0.038, 0.076, 0.152)


def run(out, quick=False, densities=DENSITIES):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for nu in densities or DENSITIES:
        scene, x0, strength = setup(quick, nu, strengths=(0.0, 2e8, 2e9))
        scene = with_outer_step(scene, strength)
        start = time.perf_counter()
        records, f0, tau = simulate_cooling(scene, strength, 3.0 if quick else 10.0)
        measured, _ = analyse(scene, records, x0, strength, f0)
        reference = np.mean(measured[0]["dissipation_ratio"])  # x = 0: the gas's own Haff offset
        xs, ys, es = [], [], []
        for m in measured[1:]:
            keep = (m["x"] <= 10) & (m["dissipation_ratio"] > 0)
            xs += list(m["x"][keep])
            ys += list(np.log(m["dissipation_ratio"][keep] / reference))
            es += list(np.sqrt(2.0 / m["collisions"][keep]))
        alpha, error = fitting.arrhenius_slope(xs, ys, es)
        results[nu] = {"x": xs, "log_ratio": ys, "error": es, "alpha": alpha, "alpha_error": error,
                       "haff_offset": float(reference), "wall_seconds": time.perf_counter() - start,
                       "number": scene.particles.number, "every": scene.long_range.every,
                       "chosen": scene.long_range.chosen,
                       "duration_s": float(records.time[-1] - records.time[0])}
    return write(out, results, quick)


KEPT = ("alpha", "alpha_error", "haff_offset", "wall_seconds", "number", "every", "chosen", "duration_s",
        "thesis_barrier_alpha")


def thesis_barrier_slope(nu, x, error):
    """The Arrhenius slope the thesis's own effective barrier (eq 4.25 with eq 4.26) gives over
    the same windows ``x`` and weights: what a fit over this x range should find, were the
    thesis's barrier exact (its Fit 1 spans a wider range, and alpha falls with the range)."""
    delta, epsilon = theory.barrier_fit_parameters(nu)
    predicted = np.log(np.asarray(theory.quadratic_barrier_correction(np.asarray(x), delta, epsilon)))
    return fitting.arrhenius_slope(x, predicted, error)[0]


def reanalyse(out):
    """arrhenius.{md,json,png} again from the files of an earlier run in ``out`` (no simulation)."""
    out = pathlib.Path(out)
    previous = json.loads((out / "arrhenius.json").read_text())
    results = {}
    with h5py.File(out / "arrhenius.h5", "r") as f:
        for nu in (nu for nu in DENSITIES if str(nu) in previous):
            entry = previous[str(nu)]
            results[nu] = {**entry, **{key: f[f"nu_{nu}/{key}"][()].tolist() for key in ("x", "log_ratio", "error")}}
    return write(out, results, previous["quick"])


def write(out, results, quick):
    """arrhenius.{h5,md,json,png} in ``out``; returns the JSON's numbers."""
    host = machine()
    for nu, r in results.items():
        r["thesis_barrier_alpha"] = thesis_barrier_slope(nu, r["x"], r["error"])
    tmp = out / "arrhenius.h5.tmp"
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        for nu, r in results.items():
            for key in ("x", "log_ratio", "error"):
                f[f"nu_{nu}/{key}"] = np.asarray(r[key])
            f[f"nu_{nu}"].attrs["alpha"], f[f"nu_{nu}"].attrs["alpha_error"] = r["alpha"], r["alpha_error"]
        f.attrs["machine"] = json.dumps(host)
    tmp.replace(out / "arrhenius.h5")
    lines = ["# Arrhenius plots and alpha(nu) (thesis Fig 4.11, Table 4.1, Table 4.2 Fit 1)", "",
             f"Mode: {'quick (N = 216, 3 Haff times)' if quick else 'full (N = 1000, 10 Haff times)'}; "
             f"{machine_line(host)}; r = 0.85, minimum-image direct sum kicked every K steps; x(0) as for the "
             "thesis's c_b = 2e8 and 2e9 at m T_g(0) = 1e-10 J.", "",
             "| nu | alpha (ours) | Table 4.2 Fit 1 | Fit 3 | Table 4.1 fit A / B | Debye-Hueckel at x = 3 | "
             "eq 4.25-4.26 over our windows | x=0 member I/I0_Haff | K | t simulated [s] | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for nu, r in results.items():
        t = theory.THESIS_TABLE_4_2[nu]
        dh = -np.log(float(theory.screened_correction(3.0, nu))) / 3.0
        lines.append(f"| {nu} | {r['alpha']:.3f} +- {r['alpha_error']:.3f} | {t['alpha_1']} | {t['alpha_3']} | "
                     f"{float(theory.arrhenius_alpha(nu, 'A')):.3f} / {float(theory.arrhenius_alpha(nu, 'B')):.3f} | "
                     f"{dh:.3f} | {r['thesis_barrier_alpha']:.3f} | {r['haff_offset']:.3f} | {r['every']} | {r['duration_s']:.3g} | "
                     f"{r['wall_seconds']:.0f} |")
    reach = max(max(r["x"]) for r in results.values())
    chosen = {r["chosen"] for r in results.values() if r["chosen"]}
    lines += ["", "The column 'eq 4.25-4.26 over our windows' is the slope that the thesis's own effective barrier "
              "(eq 4.25 with eq 4.26, fitted to its elastic sweeps) gives over the same windows and weights. The "
              "thesis's Fit 1 is a linear fit, over x < 12 as here, to its dissipative Arrhenius points, which it "
              "calls strongly scattered (its footnote 6); at every density it lies above that column "
              "(the effective alpha of eq 4.25 falls with x, as delta - epsilon x at small x), so the thesis's Fit 1 "
              "and its eq 4.25-4.26 disagree with each other, and a cooling run can agree with only one of them.",
              "", "The Debye-Hueckel column is the effective alpha = -ln(factor)/x of the parameter-free screened "
              f"barrier at x = 3, for orientation (it depends on x). Our windows reach x = {reach:.3g}; the thesis's "
              "runs went to far lower temperatures, and its Arrhenius points scatter strongly (its footnote 6). "
              "Errors are statistical only."
              + (" The quick mode's hot start (f0 t_c = 0.03) and N = 216 add biases we have not measured." if quick
                 else "")]
    lines += [f"Outer step: {c}" for c in sorted(chosen)]
    (out / "arrhenius.md").write_text("\n".join(lines) + "\n")
    numbers = {str(nu): {k: r[k] for k in KEPT} for nu, r in results.items()}
    write_results(out / "arrhenius.json", {"quick": quick, **numbers})
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    for i, (nu, r) in enumerate(results.items()):
        left.errorbar(r["x"], r["log_ratio"], r["error"], fmt="o", ms=3, color=f"C{i}", label=f"nu = {nu}")
        xx = np.linspace(0, max(r["x"]), 20)
        left.plot(xx, -r["alpha"] * xx, "-", color=f"C{i}")
    left.set(xlabel="x = E_b/(m T_g)", ylabel="ln(I/I0)", title="Arrhenius plot (Fig 4.11 left)")
    left.legend(fontsize=8)
    nus = np.array(list(results))
    right.errorbar(nus, [r["alpha"] for r in results.values()], [r["alpha_error"] for r in results.values()],
                   fmt="o", label="granjax")
    right.plot(nus, [theory.THESIS_TABLE_4_2[nu]["alpha_1"] for nu in nus], "s", mfc="none", label="thesis Fit 1")
    grid = np.linspace(0.0, 0.16, 50)
    for fit in ("A", "B"):
        right.plot(grid, theory.arrhenius_alpha(grid, fit), "--", label=f"eq 4.22 fit {fit}")
    right.set(xlabel="nu", ylabel="alpha(nu)", title="alpha(nu) (Fig 4.11 right)")
    right.legend(fontsize=8)
    save_figure(fig, out / "arrhenius.png")
    return numbers


def main(argv=None):
    main_for(__doc__, "arrhenius", run, argv, densities_option(DENSITIES))


if __name__ == "__main__":
    configure_cpu()
    main()
