"""The pair distribution of a charged elastic gas beside liquid-state theory: thesis Fig 4.6.

The thesis plots g(r) at nu = 0.076 (N = 1000, elastic, in equilibrium) for several repulsion
strengths: the stronger the repulsion, the lower g(2a) and the further out the peak. Here the
same gas (the sweeps' elastic scene of :mod:`experiments.barrier_sweep`: the minimum-image direct
sum, equilibrated at its design temperature, then NVE) at several couplings x = E_b/(m T_g), one
ensemble member each; g(r) from the production snapshots in bins of 0.05 diameters from contact
(pairs closer than 2a, soft overlaps, left out), its error from the Poisson count per bin.
Beside it, with no fitted parameter, the Ornstein-Zernike g(r) (granjax.theory.liquid) at each
member's measured x, averaged over the same bins: HNC and the BPGG Coulomb bridge. Per coupling:
chi^2 per bin and the largest pull over [2a, 4 diameters], and the contact value by appendix C's
extrapolation of both.

    python -m experiments.pair_structure [--quick] [--out experiments/out/pair_structure]

Full: N = 1000 (the thesis's), x = 0, 2, 6, 12, 25, 24 snapshots 2000 steps apart.
Quick: N = 216, x = 0 and 4, 8 snapshots (the pipeline; errors ~3x the full run's).
"""

import json
import pathlib
import time

import h5py
import jax
import jax.numpy as jnp
import numpy as np

from experiments.barrier_sweep import elastic_scene, strengths_for
from experiments.barrier_theory import appendix_c_contact, bin_averages
from experiments.common import machine_line, main_for, save_figure, write_results
from granjax.analysis import observables
from granjax.runtime.host import configure_cpu, machine
from granjax.studies import sweep
from granjax.theory import liquid

VOLUME_FRACTION = 0.076
BIN = 0.05  # diameters
COMPARED = 4.0  # diameters: the pulls are taken inside this distance
SHOWN = 6.0  # diameters (or half the box, if less)
CLOSURES = ("hnc", "bpgg")


def measure(quick):
    """(scene, sweep result, collision ratio) of the elastic gas at the design couplings."""
    couplings = np.array([0.0, 4.0] if quick else [0.0, 2.0, 6.0, 12.0, 25.0])
    scene = elastic_scene(VOLUME_FRACTION, 216 if quick else 1000, 50, records_per_block=10)
    result = sweep.equilibrium_sweep(scene, strengths_for(scene, couplings), production_blocks=8 if quick else 24,
                                     thermalize=True, drift_tolerance=0.05, max_equilibration_blocks=25, strict=False)
    return scene, couplings, result, sweep.collision_ratio(scene, result)


def measured_g(snapshots, box, diameter, edges):
    """(g [B], standard error [B]) of one member's snapshots [S, N, 3] in bins ``edges`` (in
    diameters), the error from the Poisson count of the pairs in each bin (the snapshots, 2000
    steps or ~1.5 mean free times apart, taken as independent)."""
    snapshots = np.asarray(snapshots)
    count, number = snapshots.shape[0], snapshots.shape[1]
    g = np.asarray(observables.pair_distribution(snapshots, box, edges * diameter)[1])
    shells = 4.0 / 3.0 * np.pi * np.diff((edges * diameter) ** 3)
    ideal = count * 0.5 * number * (number - 1) * shells / box**3  # pairs an ideal gas puts in each bin
    return g, np.sqrt(np.maximum(g * ideal, 1.0)) / ideal


def theory_g(couplings, edges):
    """{closure: (g on the bins [M, B], contact value [M], g on the solver's grid [M, R])} at each
    member's measured coupling, and the grid r [R] (diameters)."""
    grid_r, curves = None, {}
    for closure in CLOSURES:
        solved = jax.vmap(lambda x, c=closure: liquid.pair_correlation(VOLUME_FRACTION, x, closure=c))(
            jnp.asarray(couplings, float))
        if not np.all(np.asarray(solved.residual) < 1e-9):
            raise RuntimeError(f"pair_structure: no OZ solution with {closure} at x = {list(couplings)}")
        grid_r = np.asarray(solved.r[0])
        g = np.asarray(solved.g)
        curves[closure] = (np.array([bin_averages(grid_r, row, edges) for row in g]), np.asarray(solved.contact), g)
    return grid_r, curves


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    scene, design, result, ratio = measure(quick)
    p = scene.particles
    diameter = 2.0 * p.radius
    # minimum-image distances count every pair only up to half the box
    edges = np.arange(1.0, min(SHOWN, 0.5 * p.box_side / diameter) + 0.5 * BIN, BIN)
    centres = 0.5 * (edges[1:] + edges[:-1])
    compared = centres < COMPARED
    grid_r, curves = theory_g(ratio.order_parameter, edges)
    numbers = {"machine": machine(), "quick": quick, "number": p.number, "volume_fraction": VOLUME_FRACTION,
               "bin_diameters": BIN, "compared_to_diameters": COMPARED, "snapshots": int(result.snapshots.shape[0]),
               "members": []}
    measured = []
    for m, design_x in enumerate(design):
        g, error = measured_g(result.snapshots[:, m], p.box_side, diameter, edges)
        measured.append((g, error))
        entry = {"design_x": float(design_x), "x": float(ratio.order_parameter[m]),
                 "contact_appendix_c": float(appendix_c_contact(centres, g)), "peak_at": float(centres[np.argmax(g)]),
                 "closures": {}}
        for closure, (binned, contact, fine) in curves.items():
            usable = compared & (error > 0)
            pull = (binned[m] - g)[usable] / error[usable]
            entry["closures"][closure] = {"chi2_per_bin": float(np.mean(pull**2)), "max_abs_pull": float(np.abs(pull).max()),
                                          "bins": int(usable.sum()), "contact": float(contact[m]),
                                          "contact_appendix_c": float(appendix_c_contact(grid_r, fine[m])),
                                          "peak_at": float(centres[np.argmax(binned[m])])}
        numbers["members"].append(entry)
    numbers["wall_seconds"] = time.perf_counter() - start
    write(out, numbers, centres, measured, curves)
    return numbers


def write(out, numbers, centres, measured, curves):
    tmp = out / "pair_structure.h5.tmp"
    with h5py.File(tmp, "w") as f:
        f.attrs["machine"] = json.dumps(numbers["machine"])
        f["r_diameters"] = centres
        f["g"] = np.array([g for g, _ in measured])  # [member, bin]
        f["g_error"] = np.array([e for _, e in measured])
        f["x"] = [m["x"] for m in numbers["members"]]
        for closure, (binned, _, _) in curves.items():
            f[f"theory/{closure}"] = binned
    tmp.replace(out / "pair_structure.h5")
    write_results(out / "pair_structure.json", numbers)
    (out / "pair_structure.md").write_text(summary(numbers))
    plot(out / "pair_structure.png", numbers, centres, measured, curves)


def summary(numbers):
    lines = ["# The pair distribution of a charged elastic gas beside the OZ theory (thesis Fig 4.6)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; {machine_line(numbers['machine'])}; "
             f"{numbers['wall_seconds']:.0f} s. N = {numbers['number']}, nu = "
             f"{numbers['volume_fraction']}, elastic, minimum-image direct sum; g(r) from {numbers['snapshots']} "
             f"snapshots in bins of {numbers['bin_diameters']} diameters (error: the Poisson count per bin). "
             f"Theory at each gas's measured x, no fitted parameter, averaged over the same bins; pulls over "
             f"[2a, {numbers['compared_to_diameters']:g} diameters].", "",
             "| x (design) | x (measured) | peak at [2a] (measured / HNC) | g(2a) appendix C (measured / HNC / BPGG) | "
             "g(2a) exact (HNC / BPGG) | chi^2 per bin, max pull: HNC | BPGG |", "|---|---|---|---|---|---|---|"]
    for e in numbers["members"]:
        hnc, bpgg = e["closures"]["hnc"], e["closures"]["bpgg"]
        lines.append(f"| {e['design_x']:g} | {e['x']:.3g} | {e['peak_at']:.3g} / {hnc['peak_at']:.3g} | "
                     f"{e['contact_appendix_c']:.3f} / {hnc['contact_appendix_c']:.3f} / {bpgg['contact_appendix_c']:.3f} | "
                     f"{hnc['contact']:.3f} / {bpgg['contact']:.3f} | {hnc['chi2_per_bin']:.2f}, {hnc['max_abs_pull']:.1f} | "
                     f"{bpgg['chi2_per_bin']:.2f}, {bpgg['max_abs_pull']:.1f} |")
    lines += ["", "Beside the thesis (Fig 4.6, nu = 0.076, N = 1000): the stronger the repulsion, the lower g(2a) "
              "and the further out the peak, as here. The thesis gives no numbers to set beside ours; the theory is "
              "the independent reference. The measured gas has the minimum-image direct sum, the theory a "
              "neutralising background; the appendix-C column is what a histogram's linear extrapolation reads, "
              "which differs from the exact contact value where g(r) rises steeply (large x).", ""]
    return "\n".join(lines)


def plot(path, numbers, centres, measured, curves):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, (entry, (g, error)) in enumerate(zip(numbers["members"], measured)):
        ax.errorbar(centres, g, error, fmt="o", ms=2.5, color=f"C{i}", label=f"x = {entry['x']:.3g}")
        ax.plot(centres, curves["hnc"][0][i], "-", color=f"C{i}", lw=1)
        ax.plot(centres, curves["bpgg"][0][i], "--", color=f"C{i}", lw=1)
    ax.set(xlabel="r / 2a", ylabel="g(r)", title=f"Fig 4.6: nu = {numbers['volume_fraction']}, N = {numbers['number']}; "
           "lines: HNC (solid), BPGG (dashed)")
    ax.legend(fontsize=8)
    save_figure(fig, path)


def main(argv=None):
    configure_cpu()
    main_for(__doc__, "pair_structure", run, argv)


if __name__ == "__main__":
    main()
