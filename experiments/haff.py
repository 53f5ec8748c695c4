"""Homogeneous cooling without long-range forces: thesis Figs 4.3-4.5 (Haff's law, Enskog frequency).

N = 5832 spheres (the thesis's, Fig 4.3), nu = 0.076, periodic, t_c = 1e-3 s, dt = t_c/50,
m T_g(0) = 1e-10 J; elastic equilibration, then dissipation (r = 0.9, and r = 0.75, 0.99 for the
restitution panel of Fig 4.4, and r = 1, whose collision count measures the soft contacts' own
offset from Enskog's hard-sphere rate); an ensemble of 4 seeds, run to f0_E(0) t = 50. Writes one H5MD
file per restitution, ``haff.png``, ``haff.md`` and ``haff.json`` into the output folder.

    python -m experiments.haff [--quick] [--out experiments/out/haff]

Quick: N = 1000 (the embedded demo scene), r = 0.9, 2 members, f0_E(0) t = 8.
"""

import argparse
import json
import pathlib
import time

import numpy as np

import granjax
from granjax import theory
from granjax.analysis.observables import haff_comparison
from experiments.common import machine_line, write_results
from granjax.runtime.host import configure_cpu, machine

THESIS_NUMBER = 5832  # Fig 4.3


def scene_for(restitution, members, collision_times, quick, number=THESIS_NUMBER):
    """The demo scene (nu = 0.076) with ``number`` grains, run to ``collision_times`` / f0_E(0)."""
    base = granjax.demo_scene().replace(particles={"number": number})
    p = base.particles
    # f0_E(0) at the initial temperature sets the duration in collision times
    f0 = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, p.temperature, p.volume_fraction))
    return base.replace(
        contact={"restitution": restitution},
        integration={"duration": collision_times / f0, "equilibration": 0.25, "record_every": 250,
                     "records_per_block": 40 if quick else 100},
        output={"snapshot_every": 0},
        ensemble={"members": members},
    ), f0


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    restitutions = [0.9] if quick else [0.9, 0.75, 0.99, 1.0]  # r = 1: the soft contacts' own offset from Enskog
    members = 2 if quick else 4
    horizon = 8.0 if quick else 50.0
    number = 1000 if quick else THESIS_NUMBER
    results = {}
    for r in restitutions:
        scene, _ = scene_for(r, members, horizon, quick, number)
        start = time.perf_counter()
        records = granjax.run(scene, str(out / f"haff_r{r:.2f}.h5"), progress=not quick, overwrite=True)
        a = haff_comparison(scene, records)
        a["wall_seconds"] = time.perf_counter() - start
        a["members"] = members
        a["number"] = number
        results[r] = a
    summary = summarize(results, quick, number, machine())
    (out / "haff.md").write_text(summary["markdown"])
    write_results(out / "haff.json", summary["numbers"])
    plot(results, out / "haff.png")
    return summary["numbers"]


def summarize(results, quick, number, host):
    numbers = {"machine": host}
    lines = [
        "# Homogeneous cooling: Haff's law and the Enskog collision frequency (thesis Figs 4.3-4.5)",
        "",
        f"Mode: {'quick (CI)' if quick else 'full'}; {machine_line(host)}. N = {number} (the thesis's Fig 4.3: 5832), nu = 0.076, periodic, t_c = 1e-3 s, dt = t_c/50, "
        "m T_g(0) = 1e-10 J after 0.25 s of elastic equilibration; contacts only (no long-range forces).",
        "",
        "| r | members | f0_E(0) t reached | max abs(E/E_Haff - 1) | E/E0 at end (sim / Haff / eq 4.14 as printed) "
        "| C / (N/2 int f_E dt) | f/f_E in 8 windows: max abs dev | wall s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r, a in results.items():
        energy_error = float(np.max(np.abs(a["energy_ratio"] / a["haff_ratio"] - 1)))
        ratio = a["frequency"] / a["enskog"]
        numbers[f"{r:.2f}"] = {
            "members": a["members"], "number": a["number"], "collision_times": float(a["collision_times"][-1]),
            "max_energy_error": energy_error, "frequency_ratio_mean": float(ratio.mean()),
            "frequency_ratio_max_deviation": float(np.max(np.abs(ratio - 1))), "wall_seconds": a["wall_seconds"],
            "final_energy_ratio": float(a["energy_ratio"][-1]), "final_haff_ratio": float(a["haff_ratio"][-1]),
            "final_thesis_printed_ratio": float(a["thesis_printed_ratio"][-1]),
            "collision_ratio": float(a["collision_ratio"]), "collisions_total": float(a["collisions_total"]),
        }
        lines.append(
            f"| {r} | {a['members']} | {a['collision_times'][-1]:.1f} | {energy_error:.3%} | "
            f"{a['energy_ratio'][-1]:.4f} / {a['haff_ratio'][-1]:.4f} / {a['thesis_printed_ratio'][-1]:.4f} | "
            f"{a['collision_ratio']:.4f} (of {a['collisions_total']:.0f}) | {np.max(np.abs(ratio - 1)):.3%} | {a['wall_seconds']:.0f} |"
        )
    lines += [
        "",
        "r = 1 is the elastic reference (not in the thesis): its C / (N/2 int f_E dt) is the soft contacts' own "
        "offset from the hard-sphere Enskog rate; the counts of the dissipative runs fall below it by more, the "
        "stronger the dissipation. The thesis compares the rates by eye on a log-log plot (Fig 4.3).",
        "",
        "Haff's law here is the solution of the thesis's own energy balance, eq 4.16 / A.26, "
        "E(t) = E(0)/(1 + (1 - r^2) f0_E(0) t / 6)^2. Eq 4.14 as printed has 1/2 instead of 1/6; the column "
        "'as printed' shows how far that would be from the data: the printed factor is a typo, and the "
        "thesis's own Figs 4.3-4.4 (which agree with simulations) cannot have used it.",
        "",
        "Thesis: the simulations follow Haff's law with the Enskog factor g0(2a) = 1.219 (Fig 4.4 left), "
        "deviations grow with dissipation (Fig 4.4 right, clustering for strong dissipation), and the dissipation "
        "rate follows I0 ~ T^(3/2) (Fig 4.5). Our frequency ratio f/f_E is measured in 8 equal windows "
        "against eq 4.12 at the measured temperature; each window's Poisson error is sqrt(8/C).",
    ]
    return {"markdown": "\n".join(lines) + "\n", "numbers": numbers}


def plot(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for r, a in results.items():
        line, = axes[0].loglog(a["collision_times"][1:], a["energy_ratio"][1:], "o", ms=3, label=f"sim r = {r}")
        axes[0].loglog(a["collision_times"][1:], a["haff_ratio"][1:], "-", color=line.get_color(), label=f"Haff r = {r}")
        axes[1].loglog(a["window_time"], a["frequency"], "o", ms=3, color=line.get_color(), label=f"sim r = {r}")
        axes[1].loglog(a["window_time"], a["enskog"], "-", color=line.get_color(), label="Enskog, eq 4.12")
        axes[2].loglog(a["window_temperature"] * 1.0472e-6, -a["dissipation"], "o", ms=3, color=line.get_color(), label=f"sim r = {r}")
        axes[2].loglog(a["window_temperature"] * 1.0472e-6, -a["dissipation_theory"], "-", color=line.get_color(), label="-I0, eq 4.16")
    axes[0].set(xlabel="f0_E(0) t", ylabel="E_kin(t)/E_kin(0)", title="Fig 4.4: kinetic energy")
    axes[1].set(xlabel="t [s]", ylabel="f [1/s]", title="Fig 4.3: collision frequency")
    axes[2].set(xlabel="m T_g [J]", ylabel="-I [W]", title="Fig 4.5: dissipation rate")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="CI size: N = 1000, r = 0.9, 2 members, f0 t = 8")
    parser.add_argument("--out", default="experiments/out/haff")
    args = parser.parse_args(argv)
    numbers = run(args.out, quick=args.quick)
    print(json.dumps(numbers, indent=2))


if __name__ == "__main__":
    configure_cpu()
    main()
