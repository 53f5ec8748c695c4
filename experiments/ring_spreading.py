"""The spreading equation of a viscous ring: thesis Figs 5.6-5.8 (eq 5.19 solved by the method of lines).

tau(x, theta) for the viscosity ansatz nu* = nu_0 s^alpha tau^beta (eq 5.15), from an analytic
Gaussian and from the tau(R) profile of a drawn MD initial ring (N = 4728, tau_0 = 0.3, R_0 = 0.09,
the thesis ring of granjax.rings.thesis_ring), at the thesis's viscous times theta = 0 ... 0.035;
the variance V(theta) of eq 5.24 for several (alpha, beta) (Fig 5.8); and the constant-viscosity
case against Pringle's exact solution (the thesis's ref [100]).

    python -m experiments.ring_spreading [--quick] [--out experiments/out/ring_spreading]

Quick: 300 cells in x and four (alpha, beta) sets; full: 1200 cells and eight sets.
"""

import pathlib
import time

import h5py
import jax
import numpy as np

from experiments.common import main_for, save_figure, stamp_machine, write_results, write_summary
from granjax import rings
from granjax.boundary import Boundary
from granjax.initial import keplerian_ring
from granjax.runtime.host import configure_cpu
from granjax.theory import spreading

THETA = np.array([0.0, 0.007, 0.014, 0.021, 0.028, 0.035])  # Figs 5.6 and 5.7
GAUSSIAN_WIDTH = 0.03  # in x; the thesis does not state the width of its analytic Gaussian


def md_profile(edges):
    """tau on the x cells from one drawn thesis ring (eq 5.5 in annuli R = R_0 x^2)."""
    scene = rings.thesis_ring()
    boundary = Boundary("walls", (scene.box_side, scene.box_side, scene.box_height))
    radius = np.full(scene.number, scene.particle_radius)
    position, _ = keplerian_ring(jax.random.PRNGKey(0), radius, scene.central, boundary, ring_radius=scene.ring_radius, width=scene.width,
                                 thickness=scene.thickness, dispersion=0.0)
    return rings.optical_depth(position, scene.particle_radius, scene.central, scene.ring_radius * edges**2)


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cells = 300 if quick else 1200
    edges = np.linspace(0.6, 1.4, cells + 1)
    x = 0.5 * (edges[1:] + edges[:-1])
    gaussian = 0.3 * np.exp(-0.5 * ((x - 1.0) / GAUSSIAN_WIDTH) ** 2)
    md = md_profile(edges)
    sets = [(0.0, 0.0), (1.5, 0.0), (1.5, 1.0), (0.0, 1.0)] if quick else [
        (0.0, 0.0), (1.0, 0.0), (1.5, 0.0), (3.0, 0.0), (5.0, 0.0), (0.0, 1.0), (1.5, 1.0), (1.5, 2.0)]
    theta_fine = np.linspace(0.0, 0.035, 36)
    solutions, numbers = {}, {"quick": quick, "cells": cells, "sets": {}}
    start = time.perf_counter()
    for alpha, beta in sets:
        for name, tau0 in (("gaussian", gaussian), ("md", md)):
            sol = spreading.spread(tau0, edges, theta_fine, alpha=alpha, beta=beta)
            solutions[(alpha, beta, name)] = sol
        variance = np.array([spreading.radial_moments(x, t, edges)[2] for t in solutions[(alpha, beta, "md")].optical_depth])
        slope = np.polyfit(theta_fine[5:], variance[5:], 1)[0]
        sol = solutions[(alpha, beta, "md")]
        numbers["sets"][f"{alpha},{beta}"] = {
            "variance_0": float(variance[0]), "variance_end": float(variance[-1]), "slope_dV_dtheta": float(slope),
            "mass_drift": float(np.max(np.abs(sol.mass / sol.mass[0] - 1.0))), "min_tau": float(sol.optical_depth.min()),
        }
    numbers["solve_seconds"] = time.perf_counter() - start
    # Pringle: the alpha = beta = 0 solver against the exact Green's function from theta0 = 0.002 on
    start_theta = 0.002
    exact0 = spreading.pringle_solution(x**2, start_theta)
    pringle = spreading.spread(exact0, edges, THETA)
    errors = [float(np.max(np.abs(t - spreading.pringle_solution(x**2, start_theta + th))) / exact0.max())
              for th, t in zip(THETA, pringle.optical_depth)]
    numbers["pringle_max_error_over_peak"] = max(errors)
    write(out, numbers, solutions, x, edges, sets, theta_fine)
    return numbers


def write(out, numbers, solutions, x, edges, sets, theta):
    tmp = out / "ring_spreading.h5.tmp"
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        f["x"], f["edges"], f["theta"] = x, edges, theta
        for (alpha, beta, name), sol in solutions.items():
            g = f.create_group(f"alpha_{alpha}_beta_{beta}/{name}")
            g["optical_depth"], g["mass"] = sol.optical_depth, sol.mass
            g.attrs.update(alpha=alpha, beta=beta)
    tmp.replace(out / "ring_spreading.h5")
    write_results(out / "ring_spreading.json", numbers)
    lines = ["# Spreading of a viscous ring (thesis Figs 5.6-5.8, eqs 5.16-5.24)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; {numbers['cells']} finite-volume cells in x = sqrt(R/R_0) "
             f"on [0.6, 1.4], diffrax Tsit5 (rtol 1e-8); all solves took {numbers['solve_seconds']:.1f} s.", "",
             f"Constant viscosity against Pringle's exact solution: max |tau - exact| = "
             f"{numbers['pringle_max_error_over_peak']:.1e} of the peak over theta = 0 ... 0.035.", "",
             "Variance V of the radial distribution (eq 5.24, units R_0^2), from the MD initial profile:", "",
             "| alpha | beta | V(0) | V(0.035) | dV/dtheta (theta > 0.005) | mass drift | min tau |", "|---|---|---|---|---|---|---|"]
    for key, d in numbers["sets"].items():
        alpha, beta = key.split(",")
        lines.append(f"| {alpha} | {beta} | {d['variance_0']:.3e} | {d['variance_end']:.3e} | {d['slope_dV_dtheta']:.3f} | "
                     f"{d['mass_drift']:.1e} | {d['min_tau']:.1e} |")
    lines += ["", "Beside the thesis (it gives curves, no numbers): as in Fig 5.8 the variance grows about linearly in "
              "theta; with beta = 0 the slope is large and rises with alpha, and any beta > 0 lowers it strongly "
              "(the density-dependent viscosity spreads the ring less, Fig 5.7). Our analytic-Gaussian width (0.03 in "
              "x) is a choice: the thesis does not state its own.",
              "The MD initial profile is the tau(R) of one drawn thesis ring (N = 4728, tau_0 = 0.3, R_0 = 0.09; "
              "derived values, see granjax.rings.setup)."]
    write_summary(out / "ring_spreading.md", lines)
    plot(out / "ring_spreading.png", solutions, x, edges, sets, theta)


def plot(path, solutions, x, edges, sets, theta):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    shown = [i for i, t in enumerate(theta) if np.any(np.isclose(t, THETA))]
    panels = [((0.0, 0.0, "gaussian"), "Fig 5.6 left: alpha = beta = 0, Gaussian"),
              ((0.0, 0.0, "md"), "Fig 5.6 right: alpha = beta = 0, MD profile"),
              ((1.5, 1.0, "md"), "Fig 5.7 right: alpha = 1.5, beta = 1, MD profile")]
    for ax, (key, title) in zip(axes.flat, panels):
        for i in shown:
            ax.semilogy(x, np.maximum(solutions[key].optical_depth[i], 1e-6), label=f"theta = {theta[i]:.3f}")
        ax.set(xlabel="x = sqrt(R/R_0)", ylabel="tau", title=title, ylim=(1e-4, 1))
        ax.legend(fontsize=7)
    ax = axes.flat[3]
    for alpha, beta in sets:
        v = [spreading.radial_moments(x, t, edges)[2] for t in solutions[(alpha, beta, "md")].optical_depth]
        ax.plot(theta, v, label=f"alpha = {alpha}, beta = {beta}")
    ax.set(xlabel="viscous time theta", ylabel="V (R_0^2)", title="Fig 5.8: variance of tau(R)")
    ax.legend(fontsize=7)
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "ring_spreading", run, argv)


if __name__ == "__main__":
    configure_cpu()
    main()
