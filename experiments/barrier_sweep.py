"""Effective barriers from elastic sweeps: thesis Tables 4.2 (Fits 3, 4), eq 4.26, Figs 4.12-4.13.

For each density one vmapped elastic ensemble over repulsion strengths (order parameter x =
E_b/(m T_g) chosen at the initial temperature, measured at equilibrium) and replicas; the
collision-rate route of eq 4.23 gives f_E/f0_E per member with its Poisson error; optax fits give
alpha (eq 4.21), delta and epsilon (eq 4.25) per density and the six parameters of eq 4.26 over
all densities, set beside the thesis's numbers and the parameter-free Debye-Hueckel barrier.

    python -m experiments.barrier_sweep [--quick] [--out experiments/out/barrier_sweep]

Quick: N = 216, x in {0, 1, 2, 3, 4.5}, one replica, 4 blocks of 5000 steps, f0_E t_c = 0.015.
Full: N = 1000, x up to 8, four replicas, 8 blocks (hours on this machine).
"""

import json
import pathlib
import time

import h5py
import numpy as np

import granjax
from experiments.common import main_for, save_figure
from granjax import fitting, sweep, theory

DENSITIES = (0.010, 0.038, 0.076, 0.152)


def measure(nu, quick):
    number = 216 if quick else 1000
    scene = granjax.Scene().replace(
        particles={"number": number, "volume_fraction": nu, "seed": 21},
        contact={"contact_time": 1e-3}, long_range={"method": "direct", "strength": -1e-30},
        integration={"record_every": 200, "records_per_block": 25})
    p = scene.particles
    unit = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, 1.0, nu))
    # the same contact-time-to-flight ratio at every density keeps the overlaps comparable
    temperature = (0.015 / 1e-3 / unit) ** 2
    scene = scene.replace(particles={"temperature": temperature})
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.5] if quick else [0.0, 0.5, 1, 2, 3, 4, 5, 6.5, 8])
    start = time.perf_counter()
    result = sweep.equilibrium_sweep(scene, -2.0 * p.radius * x * temperature / p.mass,
                                     replicas=1 if quick else 4, production_blocks=4 if quick else 8)
    ratio = sweep.collision_ratio(scene, result)
    return scene, ratio, time.perf_counter() - start


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data, numbers = {}, {"quick": quick, "densities": {}}
    for nu in DENSITIES:
        scene, ratio, wall = measure(nu, quick)
        data[nu] = ratio
        keep = ratio.order_parameter > 0
        x, y, e = ratio.order_parameter[keep], ratio.ratio[keep], ratio.error[keep]
        linear = fitting.fit_linear_barrier(x, y, e)
        quadratic = fitting.fit_quadratic_barrier(x, y, e)
        numbers["densities"][str(nu)] = {
            "x": ratio.order_parameter.tolist(), "ratio": ratio.ratio.tolist(), "error": ratio.error.tolist(),
            "collisions": ratio.collisions.tolist(), "wall_seconds": wall,
            "alpha": linear.parameters["alpha"], "alpha_error": linear.errors["alpha"],
            "delta": quadratic.parameters["delta"], "delta_error": quadratic.errors["delta"],
            "epsilon": quadratic.parameters["epsilon"], "epsilon_error": quadratic.errors["epsilon"],
            "screened_ratio": np.asarray(theory.screened_correction(ratio.order_parameter, nu)).tolist(),
            "quality_linear": linear.quality(x, y).tolist(), "quality_quadratic": quadratic.quality(x, y).tolist(),
        }
    xs = np.concatenate([data[nu].order_parameter[data[nu].order_parameter > 0] for nu in DENSITIES])
    nus = np.concatenate([np.full(int(np.sum(data[nu].order_parameter > 0)), nu) for nu in DENSITIES])
    ys = np.concatenate([data[nu].ratio[data[nu].order_parameter > 0] for nu in DENSITIES])
    es = np.concatenate([data[nu].error[data[nu].order_parameter > 0] for nu in DENSITIES])
    try:
        global_fit = fitting.fit_barrier_densities(xs, nus, ys, es)
        numbers["eq_4_26"] = {"parameters": global_fit.parameters, "errors": global_fit.errors,
                              "chi2_per_dof": global_fit.chi2 / global_fit.dof}
    except np.linalg.LinAlgError as error:  # too few points to pin six parameters
        numbers["eq_4_26"] = {"failed": str(error)}
    write(out, numbers, data)
    return numbers


def write(out, numbers, data):
    tmp = out / "barrier_sweep.h5.tmp"
    with h5py.File(tmp, "w") as f:
        for nu, ratio in data.items():
            g = f.create_group(f"nu_{nu}")
            for key in ("order_parameter", "ratio", "error", "collisions"):
                g[key] = getattr(ratio, key)
    tmp.replace(out / "barrier_sweep.h5")
    (out / "barrier_sweep.json").write_text(json.dumps(numbers, indent=2))
    lines = ["# Effective barriers from elastic sweeps (Table 4.2, eq 4.26, Figs 4.12-4.13)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; minimum-image direct sum, collision-rate route of "
             "eq 4.23 (f_E/f0_E, Poisson errors).", "",
             "| nu | alpha (4.21) | thesis Fit 3 / Fit 1 | delta (4.25) | thesis delta | epsilon | thesis epsilon | "
             "max abs(ln(data/DH))/sigma |", "|---|---|---|---|---|---|---|---|"]
    for nu in DENSITIES:
        d = numbers["densities"][str(nu)]
        t = theory.THESIS_TABLE_4_2[nu]
        ratio = np.array(d["ratio"])
        pulls = np.abs(np.log(ratio / np.array(d["screened_ratio"]))) / (np.array(d["error"]) / ratio)
        lines.append(f"| {nu} | {d['alpha']:.3f} +- {d['alpha_error']:.3f} | {t['alpha_3']} / {t['alpha_1']} | "
                     f"{d['delta']:.3f} +- {d['delta_error']:.3f} | {t['delta']} | {d['epsilon']:.4f} +- "
                     f"{d['epsilon_error']:.4f} | {t['epsilon']} | {pulls.max():.2f} |")
    g = numbers["eq_4_26"]
    lines += ["", "Eq 4.26 over all densities: " + (
        ", ".join(f"{k} = {v:.3f} +- {g['errors'][k]:.3f} (thesis {theory.THESIS_BARRIER_FIT[k]})"
                  for k, v in g["parameters"].items()) + f"; chi2/dof = {g['chi2_per_dof']:.2f}"
        if "parameters" in g else f"not determined ({g['failed']})"),
        "", "DH: the Debye-Hueckel barrier exp(-x/(1 + 2 sqrt(6 nu x))), no fitted parameter; the last column is the "
        "largest deviation from it in standard errors.", "",
        "Where we differ from the thesis: our x range is narrower (quick mode x <= 4.5; the thesis goes to 25), so "
        "epsilon, which acts at large x, is weakly determined; our temperatures are hotter relative to the contact "
        "time (f0 t_c = 0.015) and N smaller."]
    (out / "barrier_sweep.md").write_text("\n".join(lines) + "\n")
    plot(out / "barrier_sweep.png", data)


def plot(path, data):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    xx = np.linspace(0, max(float(r.order_parameter.max()) for r in data.values()), 100)
    ax.semilogy(xx, np.exp(-xx), "k-", label="exp(-x), nu -> 0")
    for i, (nu, r) in enumerate(data.items()):
        ax.errorbar(r.order_parameter, r.ratio, r.error, fmt="o", color=f"C{i}", label=f"nu = {nu}")
        ax.semilogy(xx, theory.screened_correction(xx, nu), "-", color=f"C{i}", lw=1)
        delta, epsilon = theory.barrier_fit_parameters(nu)
        ax.semilogy(xx, theory.quadratic_barrier_correction(xx, delta, epsilon), ":", color=f"C{i}", lw=1)
    ax.set(xlabel="x = E_b/(m T_g(inf))", ylabel="f_E/f0_E", title="solid: Debye-Hueckel; dotted: thesis eq 4.25/4.26")
    ax.legend(fontsize=8)
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "barrier_sweep", run, argv)


if __name__ == "__main__":
    main()
