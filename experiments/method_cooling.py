"""Long-range methods in a cooling gas: thesis Figs 3.11 (repulsive) and 3.12 (attractive).

The same cooling run (r = 0.85, periodic box, elastic equilibration first) with each long-range
method in turn: the thesis's N^2 reference (minimum image with the shifted force of eq 3.18 at
r_oco = L/2, as in Fig 3.10), HLC with monopoles ("m") and with quadrupoles ("m+q"), and the
true neutralised periodic sum (PME), which has a controlled accuracy (tests/test_pme.py). One
vmapped ensemble per method and density, one member per strength: c_b = 2e7 and 2e8
(repulsive) and c_e = -2e7 (attractive), with x(0) = E/(m T_g(0)) as in the thesis at m T_g(0) =
1e-10 J (the scaling of experiments/repulsive_cooling.py). Measured: m T_g(t)/|E| per member and
method, and where each method parts from the N^2 run (T_g ratio beyond three standard errors of
the temperature of N particles, sqrt(2/(3N)) relative, for two consecutive records).

    python -m experiments.method_cooling [--quick] [--out experiments/out/method_cooling]

Quick mode: N = 216, HLC H = 1 with the 27-cell near field, 0.2 Haff times; this shows the
pipeline, not the thesis's parting, which sets in once m T_g < E_b (x > 1), reached only at
c_b = 2e8 after several Haff times. Full mode: N = 4913, H = 2 and the inner cut-off sphere (the
thesis's choices), 8 Haff times (days on this machine).
"""

import json
import pathlib
import time

import h5py
import numpy as np

from experiments.common import main_for, save_figure
from experiments.repulsive_cooling import setup, simulate_cooling
from granjax import theory

THESIS_STRENGTHS = (2e7, 2e8, -2e7)  # c_b, c_b, c_e of Figs 3.11 and 3.12
DENSITIES = (0.010, 0.152)


def methods(levels, near_field):
    return {
        "N^2 shifted": {"method": "direct", "images": "shifted"},
        "HLC m": {"method": "hlc", "levels": levels, "order": "m", "near_field": near_field},
        "HLC m+q": {"method": "hlc", "levels": levels, "order": "m+q", "near_field": near_field},
        "PME": {"method": "pme"},
    }


def parting(reference, other, number):
    """First record index where other/reference - 1 exceeds 3 sqrt(2/(3N)) twice in a row, or None."""
    bound = 3.0 * np.sqrt(2.0 / (3.0 * number))
    off = np.abs(other / reference - 1.0) > bound
    both = np.flatnonzero(off[:-1] & off[1:])
    return int(both[0]) if both.size else None


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # quick: the 27-cell near field, 5x cheaper than the inner cut-off sphere at N = 216 and H = 1
    number, levels, near_field, haff_times = (216, 1, "cells", 0.2) if quick else (4913, 2, "sphere", 8.0)
    curves, numbers = {}, {"quick": quick, "number": number, "levels": levels, "near_field": near_field,
                           "haff_times": haff_times, "runs": []}
    start = time.perf_counter()
    for nu in DENSITIES:
        scene, x0, strength = setup(quick, volume_fraction=nu, strengths=THESIS_STRENGTHS)
        scene = scene.replace(particles={"number": number})
        p = scene.particles
        energy = np.abs(np.asarray(theory.contact_energy(strength, p.mass, p.radius)))
        for name, long_range in methods(levels, near_field).items():
            began = time.perf_counter()
            records, _, tau = simulate_cooling(scene.replace(long_range=long_range), strength, haff_times)
            curves[(nu, name)] = (records.time, p.mass * records["temperature"] / energy[:, None])
            numbers["runs"].append({"volume_fraction": nu, "method": name, "seconds": time.perf_counter() - began,
                                    "steps": int(records.step[-1]), "haff_time": tau})
            print(json.dumps(numbers["runs"][-1]), flush=True)
        numbers[f"x0 nu={nu}"] = [float(x) for x in x0]
    numbers["wall_seconds"] = time.perf_counter() - start
    numbers["comparison"] = compare(curves, number)
    write_h5(out / "method_cooling.h5", curves, numbers)
    plot(out / "method_cooling.png", curves)
    summarise(out / "method_cooling.md", numbers)
    (out / "method_cooling.json").write_text(json.dumps(numbers, indent=2, default=float))
    return numbers


def compare(curves, number):
    """Per density, member and method: final T_g over the N^2 run's, and where it parts from it."""
    rows = []
    for nu in DENSITIES:
        time_axis, reference = curves[(nu, "N^2 shifted")]
        for name in ("HLC m", "HLC m+q", "PME"):
            _, other = curves[(nu, name)]
            for member, c in enumerate(THESIS_STRENGTHS):
                index = parting(reference[member], other[member], number)
                rows.append({"volume_fraction": nu, "c": c, "method": name,
                             "final_ratio": float(other[member, -1] / reference[member, -1]),
                             "final_mT_over_E_reference": float(reference[member, -1]),
                             "parts_at_time": None if index is None else float(time_axis[index]),
                             "parts_at_mT_over_E": None if index is None else float(reference[member, index])})
    return rows


def write_h5(path, curves, numbers):
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["numbers"] = json.dumps(numbers, default=float)
        for (nu, name), (t, ratio) in curves.items():
            group = f.create_group(f"nu={nu}/{name.replace('^', '')}")
            group["time"], group["mT_over_E"] = t, ratio
            group.attrs["members_c"] = THESIS_STRENGTHS
    tmp.replace(path)


def plot(path, curves):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(DENSITIES), len(THESIS_STRENGTHS), figsize=(15, 8), squeeze=False)
    styles = {"N^2 shifted": "k-", "HLC m": "s", "HLC m+q": "o", "PME": "r--"}
    for row, nu in enumerate(DENSITIES):
        for member, c in enumerate(THESIS_STRENGTHS):
            ax = axes[row, member]
            for name, style in styles.items():
                t, ratio = curves[(nu, name)]
                ax.loglog(t[1:], ratio[member, 1:], style, ms=3, mfc="none", label=name)
            ax.axhline(1.0, color="grey", lw=0.5)
            kind = "c_b" if c > 0 else "c_e"
            ax.set(xlabel="t [s]", ylabel="m T_g / |E|", title=f"nu = {nu}, {kind} = {c:g}")
            ax.legend(fontsize=7)
    save_figure(fig, path)


def summarise(path, numbers):
    runs = "\n".join(f"| {r['volume_fraction']} | {r['method']} | {r['steps']} | {r['seconds']:.0f} |"
                     for r in numbers["runs"])
    rows = "\n".join(
        f"| {r['volume_fraction']} | {r['c']:g} | {r['method']} | {r['final_ratio']:.3f} | "
        f"{r['final_mT_over_E_reference']:.3g} | "
        + ("-" if r["parts_at_time"] is None else f"t = {r['parts_at_time']:.3g} s, m T_g/|E| = {r['parts_at_mT_over_E']:.3g}")
        + " |" for r in numbers["comparison"])
    text = f"""# Long-range methods in a cooling gas (thesis Figs 3.11, 3.12)

Mode: {'quick' if numbers['quick'] else 'full'}; N = {numbers['number']}, HLC H = {numbers['levels']} (near field
"{numbers['near_field']}"), r = 0.85,
{numbers['haff_times']} Haff times, {numbers['wall_seconds']:.0f} s wall on this machine.

| nu | method | steps | seconds |
|---|---|---|---|
{runs}

T_g at the end over the N^2 run's, and where the method parts from it (beyond 3 standard errors
of T_g, two records in a row):

| nu | c | method | T_g / T_g(N^2) at end | m T_g/|E| (N^2) at end | parts |
|---|---|---|---|---|---|
{rows}

Thesis: HLC follows N^2 while m T_g >~ E_b and then cools more slowly for repulsion (a weaker
effective potential) and clusters earlier for attraction (a stronger one); m+q is slightly
closer to N^2 than m. The quick mode stays at m T_g > E for c = 2e7 and c_b = 2e8 alike (x(0) =
0.015 and 0.15, growing ~1.4x in 0.2 Haff times), so it cannot show that parting; its ratios measure how far the methods differ in
the hot regime (statistically: different force errors decorrelate the trajectories, so ratios
within ~sqrt(2/(3N)) = {np.sqrt(2 / (3 * numbers['number'])):.3f} are agreement). PME is the true
periodic sum; N^2 with the shifted cut-off and HLC both leave out or alter the images beyond
r_oco, and their difference from PME is that of the periodic sums (README: 4-8 % RMS force).
With H = 1 and the 27-cell near field (the quick mode) a periodic HLC has no far field left,
so "HLC m" and "HLC m+q" are the same sum there and agree to the last digit.
"""
    path.write_text(text)


def main(argv=None):
    main_for(__doc__, "method_cooling", run, argv)


if __name__ == "__main__":
    main()
