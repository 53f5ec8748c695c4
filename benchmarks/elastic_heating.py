"""How far each long-range method keeps an elastic charged gas at its temperature.

The barrier sweep's scenes (``experiments.barrier_sweep``: N = 1000, the four densities, f0_E t_c
= 0.015, long-range kicks every 50 steps): per method, one ensemble over the order parameter x =
E/(m T_g) is equilibrated at fixed T_g (velocities rescaled until the pair energy stops drifting),
then runs ``--blocks`` NVE blocks. Without dissipation an exact force keeps T_g constant up to
fluctuations; a force with errors that jump in time (a cell-centred cover or multipole grouping
that changes as particles cross cell faces) puts a correlated gas off its local potential minima
at every change and heats it. Reported per member: the relative heating rate of T_g per Enskog
collision time, (dT_g/dt)/(T_g f0_E) from a straight-line fit over production, the total energy's
rate on the same scale, and the collision-rate trend of the sweep's stationarity test (standard
errors between the halves of production).

    python -m benchmarks.elastic_heating [--densities 0.01 0.038 0.076 0.152] [--blocks 6] [--out DIR]
"""

import numpy as np

from benchmarks.timing import arguments, machine, write_report
from experiments import barrier_sweep
from experiments.common import save_figure
from granjax import theory
from granjax.runtime.host import configure_cpu
from granjax.studies import sweep

X = (0.0, 4.0, 9.0, 16.0, 25.0)
METHODS = {
    "direct (minimum image)": {"method": "direct"},
    "p3m 1e-3": {"method": "p3m", "tolerance": 1e-3},
    "hlc m H=2": {"method": "hlc", "levels": 2, "order": "m", "near_field": "sphere"},
    "hlc m+q H=2": {"method": "hlc", "levels": 2, "order": "m+q", "near_field": "sphere"},
}


def heating(nu, long_range, blocks):
    """Per x of :data:`X`: heating rates (per Enskog time) of T_g and of the total energy
    (over the kinetic), and the collision-rate trend, of one elastic NVE production."""
    plan = barrier_sweep.design(False)
    scene = barrier_sweep.elastic_scene(nu, plan.number, plan.long_range_every)
    scene = scene.replace(long_range={**long_range, "strength": -1e-30, "every": plan.long_range_every})
    p = scene.particles
    result = sweep.equilibrium_sweep(scene, barrier_sweep.strengths_for(scene, X), production_blocks=blocks,
                                     thermalize=True, drift_tolerance=plan.drift_tolerance, strict=False)
    records = result.records
    temperature = records["temperature"]
    kinetic = records["kinetic_energy"]
    total = kinetic + records["potential_energy"]
    f0 = np.asarray(theory.enskog_frequency(p.number / p.box_side**3, p.radius, temperature.mean(axis=1), nu))
    trend = sweep.rate_trend(records["collisions"])
    rows = []
    for k, x in enumerate(X):
        rows.append({"x": x,
                     "temperature_rate": float(np.polyfit(records.time, temperature[k], 1)[0] / temperature[k].mean() / f0[k]),
                     "energy_rate": float(np.polyfit(records.time, total[k], 1)[0] / kinetic[k].mean() / f0[k]),
                     "temperature_end_over_start": float(temperature[k, -5:].mean() / temperature[k, :5].mean()),
                     "rate_trend_sigma": float(trend[k]),
                     "enskog_times": float(f0[k] * (records.time[-1] - records.time[0]))})
    return rows


def main(argv=None):
    def extra(parser):
        parser.add_argument("--densities", type=float, nargs="+", default=[0.01, 0.038, 0.076, 0.152])
        parser.add_argument("--blocks", type=int, default=6)

    args, out = arguments(__doc__, None, argv, extra=extra)
    report = {"machine": machine(), "blocks": args.blocks, "x": list(X), "rows": {}}
    table = ["| density | method | " + " | ".join(f"x = {x:g}" for x in X) + " |",
             "|---|---|" + "---|" * len(X)]
    for nu in args.densities:
        for name, long_range in METHODS.items():
            rows = heating(nu, long_range, args.blocks)
            report["rows"][f"nu={nu} {name}"] = rows
            table.append(f"| {nu} | {name} | " + " | ".join(
                f"{r['temperature_rate']:.2g} ({r['temperature_end_over_start']:.2f}x)" for r in rows) + " |")
            print(table[-1], flush=True)
            write_report(out, "elastic_heating", report, _heading(report) + table)
    plot(report, out / "elastic_heating.png")


def _heading(report):
    return [f"(dT_g/dt)/(T_g f0_E) over {report['blocks']} NVE blocks, and T_g(end)/T_g(start) in brackets", ""]


def plot(report, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    densities = sorted({float(key.split()[0][3:]) for key in report["rows"]})
    fig, axes = plt.subplots(1, len(densities), figsize=(3.2 * len(densities), 3.4), sharey=True, squeeze=False)
    for ax, nu in zip(axes[0], densities):
        for name in METHODS:
            rows = report["rows"].get(f"nu={nu} {name}")
            if rows:
                ax.semilogy([r["x"] for r in rows], [max(abs(r["temperature_rate"]), 1e-7) for r in rows], "o-",
                            label=name)
        ax.set(xlabel="x = E/(m T_g)", title=f"nu = {nu}")
    axes[0][0].set_ylabel("|dT_g/dt| / (T_g f0_E)")
    axes[0][0].legend(fontsize=7)
    save_figure(fig, path)


if __name__ == "__main__":
    configure_cpu()
    main()
