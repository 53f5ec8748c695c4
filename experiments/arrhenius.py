"""Arrhenius plots at four densities: alpha(nu) of eq 4.21 from cooling runs (thesis Fig 4.11, Table 4.1).

For each nu in {0.010, 0.038, 0.076, 0.152}: the repulsive cooling run of
``experiments.repulsive_cooling`` (r = 0.85, minimum-image direct sum) with three members, x(0)
= 0 and the thesis's c_b = 2e8 and 2e9 equivalents. Per window of equal collision count,
ln(I/I0) against x = E_b/(m T_g); I0 is the x = 0 member's measured dissipation rate over Haff's at
the same temperature, so the soft-contact offset of the Enskog rate cancels. alpha is the weighted
slope through the origin over x <= 10 (sigma(ln I) = sqrt(2/C) per window).

    python -m experiments.arrhenius [--quick] [--out experiments/out/arrhenius]

Quick: N = 216, three Haff times, f0 t_c = 0.03 (overlaps reach ~0.2 a at nu = 0.010).
"""

import pathlib
import time

import h5py
import numpy as np

from experiments.common import main_for, save_figure, write_results
from experiments.repulsive_cooling import analyse, setup, simulate_cooling
from granjax import theory
from granjax.runtime.host import configure_cpu
from granjax.studies import fitting

DENSITIES = (0.010, 0.038, 0.076, 0.152)


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for nu in DENSITIES:
        scene, x0, strength = setup(quick, nu, strengths=(0.0, 2e8, 2e9))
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
                       "haff_offset": float(reference), "wall_seconds": time.perf_counter() - start}
    write(out, results, quick)
    return {str(nu): {k: v for k, v in r.items() if k in ("alpha", "alpha_error", "haff_offset", "wall_seconds")}
            for nu, r in results.items()}


def write(out, results, quick):
    tmp = out / "arrhenius.h5.tmp"
    with h5py.File(tmp, "w") as f:
        for nu, r in results.items():
            for key in ("x", "log_ratio", "error"):
                f[f"nu_{nu}/{key}"] = np.asarray(r[key])
            f[f"nu_{nu}"].attrs["alpha"], f[f"nu_{nu}"].attrs["alpha_error"] = r["alpha"], r["alpha_error"]
    tmp.replace(out / "arrhenius.h5")
    lines = ["# Arrhenius plots and alpha(nu) (thesis Fig 4.11, Table 4.1, Table 4.2 Fit 1)", "",
             f"Mode: {'quick (N = 216, 3 Haff times)' if quick else 'full (N = 1000, 10 Haff times)'}; r = 0.85, "
             "minimum-image direct sum; x(0) as for the thesis's c_b = 2e8 and 2e9 at m T_g(0) = 1e-10 J.", "",
             "| nu | alpha (ours) | Table 4.2 Fit 1 | Fit 3 | Table 4.1 fit A / B | Debye-Hueckel at x = 3 | "
             "x=0 member I/I0_Haff |", "|---|---|---|---|---|---|---|"]
    for nu, r in results.items():
        t = theory.THESIS_TABLE_4_2[nu]
        dh = -np.log(float(theory.screened_correction(3.0, nu))) / 3.0
        lines.append(f"| {nu} | {r['alpha']:.3f} +- {r['alpha_error']:.3f} | {t['alpha_1']} | {t['alpha_3']} | "
                     f"{float(theory.arrhenius_alpha(nu, 'A')):.3f} / {float(theory.arrhenius_alpha(nu, 'B')):.3f} | "
                     f"{dh:.3f} | {r['haff_offset']:.3f} |")
    lines += ["", "The Debye-Hueckel column is the effective alpha = -ln(factor)/x of the parameter-free screened "
              "barrier at x = 3, for orientation (it depends on x). Our windows reach x ~ 5; the thesis's runs went "
              "to far lower temperatures, and its Arrhenius points scatter strongly (its footnote 6). Errors are "
              "statistical only; the quick mode's hot start (f0 t_c = 0.03) and N = 216 add biases we have not "
              "measured."]
    (out / "arrhenius.md").write_text("\n".join(lines) + "\n")
    write_results(out / "arrhenius.json", {str(nu): {k: r[k] for k in ("alpha", "alpha_error", "haff_offset")}
                                           for nu, r in results.items()})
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


def main(argv=None):
    main_for(__doc__, "arrhenius", run, argv)


if __name__ == "__main__":
    configure_cpu()
    main()
