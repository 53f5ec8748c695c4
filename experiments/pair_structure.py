"""The pair distribution of a charged elastic gas beside liquid-state theory: thesis Fig 4.6.

The thesis plots g(r) at nu = 0.076 (N = 1000, elastic, in equilibrium) for several repulsion
strengths: the stronger the repulsion, the lower g(2a) and the further out the peak. Here the
same gas (the sweeps' elastic scene of :mod:`experiments.barrier_sweep`, equilibrated at its
design temperature, then NVE) at several couplings x = E_b/(m T_g), one
ensemble member each; g(r) from the production snapshots in bins of 0.05 diameters from contact
(pairs closer than 2a, soft overlaps, left out), its error from the Poisson count per bin.
Beside it, with no fitted parameter, the Ornstein-Zernike g(r) (granjax.theory.liquid) at each
member's measured x, averaged over the same bins: HNC and the BPGG Coulomb bridge. Per coupling:
chi^2 per bin and the largest pull over [2a, 4 diameters], and the contact value by appendix C's
extrapolation of both.

    python -m experiments.pair_structure [--quick] [--out experiments/out/pair_structure]

Full: N = 1000 (the thesis's), x = 0, 2, 6, 12, 25, 24 snapshots 2000 steps apart, once with the
minimum-image direct sum (the sweeps' gas) and once with PME (the neutralised periodic sum the
theory describes).
Quick: N = 216, x = 0 and 4, 8 snapshots, the direct sum (the pipeline; errors ~3x the full run's).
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
FAR = 3.0  # diameters: beyond it a fluid's g(r) is within a few % of 1 at these couplings
SHOWN = 6.0  # diameters (or half the box, if less)
CLOSURES = ("hnc", "bpgg")
DRIFT = 0.02  # the equilibrium criterion: pair-energy change per 2000-step block over the kinetic energy
METHODS = ("direct", "pme")
METHOD_NAMES = {"direct": "minimum-image direct sum (the sweeps' gas)",
                "pme": "PME, the neutralised periodic sum (the theory's system)"}


def measure(quick, method):
    """(scene, design couplings, sweep result, collision ratio) of the elastic gas with the 1/r
    force summed by ``method`` ("direct": minimum image, as the sweeps; "pme": the neutralised
    periodic sum, the system the theory describes)."""
    couplings = np.array([0.0, 4.0] if quick else [0.0, 2.0, 6.0, 12.0, 25.0])
    scene = elastic_scene(VOLUME_FRACTION, 216 if quick else 1000, 50, records_per_block=10)
    scene = scene.replace(long_range={"method": method})
    # blocks of 2000 steps (the snapshots' spacing), 2/5 of the sweeps' 5000: the sweeps' 5 % pair-energy
    # criterion per block becomes 2 %, and at least the sweeps' 10 blocks' time is spent equilibrating
    result = sweep.equilibrium_sweep(scene, strengths_for(scene, couplings), production_blocks=8 if quick else 24,
                                     thermalize=True, drift_tolerance=DRIFT, min_equilibration_blocks=5 if quick else 25,
                                     max_equilibration_blocks=10 if quick else 60, strict=False)
    return scene, couplings, result, sweep.collision_ratio(scene, result)


def measured_g(snapshots, box, diameter, edges):
    """(g [B], standard error [B], pairs per snapshot in the first bin) of one member's snapshots
    [S, N, 3] in bins ``edges`` (in diameters), the error from the Poisson count of the pairs in
    each bin (the snapshots, 2000 steps or ~1.5 mean free times apart, taken as independent)."""
    snapshots = np.asarray(snapshots)
    count, number = snapshots.shape[0], snapshots.shape[1]
    g = np.asarray(observables.pair_distribution(snapshots, box, edges * diameter)[1])
    shells = 4.0 / 3.0 * np.pi * np.diff((edges * diameter) ** 3)
    ideal = count * 0.5 * number * (number - 1) * shells / box**3  # pairs an ideal gas puts in each bin
    return g, np.sqrt(np.maximum(g * ideal, 1.0)) / ideal, float(g[0] * ideal[0] / count)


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


def compare(quick, method):
    """One method's gas against the theory: (numbers, bin centres [B], [(g, error)] per member,
    the theory's curves)."""
    scene, design, result, ratio = measure(quick, method)
    p = scene.particles
    diameter = 2.0 * p.radius
    # minimum-image distances count every pair only up to half the box
    edges = np.arange(1.0, min(SHOWN, 0.5 * p.box_side / diameter) + 0.5 * BIN, BIN)
    centres = 0.5 * (edges[1:] + edges[:-1])
    compared, far = centres < COMPARED, centres >= FAR
    grid_r, curves = theory_g(ratio.order_parameter, edges)
    duration = float(result.records.time[-1] - result.records.time[0])
    numbers = {"number": p.number, "snapshots": int(result.snapshots.shape[0]),
               "equilibration_s": result.equilibration_time, "members": []}
    measured = []
    for m, design_x in enumerate(design):
        g, error, first_bin = measured_g(result.snapshots[:, m], p.box_side, diameter, edges)
        measured.append((g, error))
        entry = {"design_x": float(design_x), "x": float(ratio.order_parameter[m]),
                 "equilibrated": bool(result.equilibrated(DRIFT)[m]),
                 # soft contacts: the pairs overlapping (r < 2a, left out) at any moment, beside the first bin's
                 "pairs_in_contact": float(ratio.collisions[m] * scene.contact.contact_time / duration),
                 "pairs_in_first_bin": first_bin,
                 "contact_appendix_c": float(appendix_c_contact(centres, g)), "peak_at": float(centres[np.argmax(g)]),
                 "far_rms": float(np.sqrt(np.mean((g[far] - 1.0) ** 2))), "closures": {}}
        for closure, (binned, contact, fine) in curves.items():
            usable = compared & (error > 0)
            pull = (binned[m] - g)[usable] / error[usable]
            entry["closures"][closure] = {"chi2_per_bin": float(np.mean(pull**2)), "max_abs_pull": float(np.abs(pull).max()),
                                          "bins": int(usable.sum()), "contact": float(contact[m]),
                                          "contact_appendix_c": float(appendix_c_contact(grid_r, fine[m])),
                                          "peak_at": float(centres[np.argmax(binned[m])]),
                                          "far_rms": float(np.sqrt(np.mean((binned[m][far] - 1.0) ** 2)))}
        numbers["members"].append(entry)
    return numbers, centres, measured, curves


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    numbers = {"machine": machine(), "quick": quick, "volume_fraction": VOLUME_FRACTION, "bin_diameters": BIN,
               "compared_to_diameters": COMPARED, "methods": {}}
    data = {}
    for method in METHODS[:1] if quick else METHODS:
        numbers["methods"][method], *data[method] = compare(quick, method)
    numbers["wall_seconds"] = time.perf_counter() - start
    write(out, numbers, data)
    return numbers


def write(out, numbers, data):
    tmp = out / "pair_structure.h5.tmp"
    with h5py.File(tmp, "w") as f:
        f.attrs["machine"] = json.dumps(numbers["machine"])
        for method, (centres, measured, curves) in data.items():
            group = f.create_group(method)
            group["r_diameters"] = centres
            group["g"] = np.array([g for g, _ in measured])  # [member, bin]
            group["g_error"] = np.array([e for _, e in measured])
            group["x"] = [m["x"] for m in numbers["methods"][method]["members"]]
            for closure, (binned, _, _) in curves.items():
                group[f"theory/{closure}"] = binned
    tmp.replace(out / "pair_structure.h5")
    write_results(out / "pair_structure.json", numbers)
    (out / "pair_structure.md").write_text(summary(numbers))
    plot(out / "pair_structure.png", numbers, data)


def _method_table(entry):
    lines = ["| x (design) | x (measured) | equilibrated | peak at [2a] (measured / HNC) | g(2a) appendix C (measured / "
             "HNC / BPGG) | g(2a) exact (HNC / BPGG) | chi^2 per bin, max pull: HNC | BPGG | rms(g - 1) beyond 3 "
             "diameters (measured / HNC) |", "|---|---|---|---|---|---|---|---|---|"]
    for e in entry["members"]:
        hnc, bpgg = e["closures"]["hnc"], e["closures"]["bpgg"]
        lines.append(f"| {e['design_x']:g} | {e['x']:.3g} | {'yes' if e['equilibrated'] else 'no'} | {e['peak_at']:.3g} / "
                     f"{hnc['peak_at']:.3g} | {e['contact_appendix_c']:.3f} / {hnc['contact_appendix_c']:.3f} / "
                     f"{bpgg['contact_appendix_c']:.3f} | {hnc['contact']:.3f} / {bpgg['contact']:.3f} | "
                     f"{hnc['chi2_per_bin']:.2f}, {hnc['max_abs_pull']:.1f} | {bpgg['chi2_per_bin']:.2f}, "
                     f"{bpgg['max_abs_pull']:.1f} | {e['far_rms']:.3f} / {hnc['far_rms']:.3f} |")
    ordered = [e for e in entry["members"] if e["far_rms"] > 10.0 * max(e["closures"]["hnc"]["far_rms"], 0.01)]
    if ordered:
        lines += ["", "Not a fluid: at x = " + ", ".join(f"{e['x']:.3g}" for e in ordered) + " the measured g(r) keeps "
                  "peaks and troughs beyond 3 diameters (rms(g - 1) over ten times the theory's), an order no fluid "
                  "has there; the theory of a homogeneous fluid does not describe that gas, and its pulls are not a "
                  "test of the theory."]
    return lines


def summary(numbers):
    first = next(iter(numbers["methods"].values()))
    lines = ["# The pair distribution of a charged elastic gas beside the OZ theory (thesis Fig 4.6)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; {machine_line(numbers['machine'])}; "
             f"{numbers['wall_seconds']:.0f} s. N = {first['number']}, nu = {numbers['volume_fraction']}, elastic; "
             f"g(r) from {first['snapshots']} snapshots in bins of {numbers['bin_diameters']} diameters (error: the "
             "Poisson count per bin), after an equilibration with the velocities rescaled to the design temperature, "
             "in NVE. Theory at each gas's measured x, no fitted parameter, averaged over the same bins; pulls over "
             f"[2a, {numbers['compared_to_diameters']:g} diameters]."]
    for method, entry in numbers["methods"].items():
        lines += ["", f"## {METHOD_NAMES[method]}", "", f"Equilibrated for {entry['equilibration_s']:.3g} s.", ""]
        lines += _method_table(entry)
    neutral = first["members"][0]
    lines += ["", f"Soft contacts deplete the bins next to contact: at x = {neutral['x']:.3g} "
              f"{neutral['pairs_in_contact']:.3g} pairs overlap (r < 2a, left out) at any moment, against "
              f"{neutral['pairs_in_first_bin']:.3g} in the first bin; hard spheres, as the theory has them, would put "
              "them just outside contact, so the measured g(r) there, and appendix C's extrapolation from it, read "
              "low by up to that fraction."]
    lines += ["", "Beside the thesis (Fig 4.6, nu = 0.076, N = 1000): the stronger the repulsion, the lower g(2a) "
              "and the further out the peak, as here. The thesis gives no numbers to set beside ours; the theory is "
              "the independent reference. The appendix-C column is what a histogram's linear extrapolation reads, "
              "which differs from the exact contact value where g(r) rises steeply (large x).", ""]
    return "\n".join(lines)


def plot(path, numbers, data):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(data), figsize=(7 * len(data), 4.5), squeeze=False)
    for ax, (method, (centres, measured, curves)) in zip(axes[0], data.items()):
        members = numbers["methods"][method]["members"]
        for i, (entry, (g, error)) in enumerate(zip(members, measured)):
            ax.errorbar(centres, g, error, fmt="o", ms=2.5, color=f"C{i}", label=f"x = {entry['x']:.3g}")
            ax.plot(centres, curves["hnc"][0][i], "-", color=f"C{i}", lw=1)
            ax.plot(centres, curves["bpgg"][0][i], "--", color=f"C{i}", lw=1)
        ax.set(xlabel="r / 2a", ylabel="g(r)", title=f"Fig 4.6, {method}: nu = {numbers['volume_fraction']}, "
               f"N = {numbers['methods'][method]['number']}; HNC solid, BPGG dashed")
        ax.legend(fontsize=8)
    save_figure(fig, path)


def main(argv=None):
    configure_cpu()
    main_for(__doc__, "pair_structure", run, argv)


if __name__ == "__main__":
    main()
