"""Instabilities of the homogeneous cooling state around r_cl and r_sh: thesis Table 4.4 (sec 4.4.6).

Table 4.4 gives, from the optical length l_opt = nu L/(2a) of the thesis's N = 1000 boxes, the
restitution below which the longest shear wave (r_sh) and the longest density wave (r_cl) of
the periodic box grow. Here the thresholds are put to the test in simulations without long-range
forces: per density one vmapped ensemble with restitutions below r_cl, between r_cl and r_sh and
above r_sh, elastic equilibration, then free cooling. The amplitudes of the box's longest waves
are measured (:func:`granjax.analysis.structure.shear_mode`, :func:`granjax.analysis.structure.density_mode`; both 1
for a gas without correlations) against the number of collisions per particle s.

The cooling is followed in Haff's scaled time: after every segment of ``SEGMENT`` steps all
velocities are rescaled to the initial temperature. For r independent of the impact speed (the
linear spring-dashpot) and f_E t_c << 1 this maps the cooling gas onto itself (the hard-sphere
dynamics has no velocity scale), so hundreds of collisions per particle cost a fixed number of
steps instead of a number growing like exp(s).

Linear hydrodynamics gives the shear mode's growth per collision: the flow at k = 2 pi/L keeps
its speed against viscous decay while T_g falls by (1 - r^2)/3 per collision (eq 4.18), and the
threshold r_sh is where viscosity wins, so d ln A_shear/ds = (r_sh^2 - r^2)/3. The measured
slope (fitted from A = 2 until the wave's flow speed reaches half the thermal speed) is set beside it.

    python -m experiments.instability [--quick] [--out experiments/out/instability]

Quick: nu = 0.152 with r = 0.40, 0.70, 0.95 and nu = 0.300 with r = 0.75, 0.90, 0.98, N = 1000,
100 collisions per particle, f0_E t_c = 0.05. Full: also nu = 0.076 and finer r grids, 300
collisions per particle.
"""

import json
import pathlib
import time

import h5py
import jax.numpy as jnp
import numpy as np

import granjax
from experiments.common import main_for, save_figure, stamp_machine, write_results, write_summary
from granjax import runner, theory
from granjax.analysis import structure
from granjax.contact import SpringDashpot
from granjax.dynamics.simulation import simulate
from granjax.forces.model import Parameters
from granjax.runtime.host import configure_cpu
from granjax.studies import sweep

SEGMENT = 500  # steps between rescalings (~0.5 collisions per particle at f0_E t_c = 0.05)
FREQUENCY_TIMES_CONTACT = 0.05  # f0_E t_c: collisions stay binary (5 % of the time in contact)
SHEAR_GROWN, DENSITY_GROWN = 5.0, 1.0  # verdict thresholds on the last-quarter amplitudes (see summarise)
LATTICE_ABOVE = 0.2  # random sequential placement jams near nu = 0.3: start from a lattice and melt it


def design(quick):
    """{volume fraction: restitutions}, collisions per particle."""
    if quick:
        return {0.152: (0.40, 0.70, 0.95), 0.300: (0.75, 0.90, 0.98)}, 100.0
    return {0.076: (0.40, 0.60, 0.80, 0.95), 0.152: (0.30, 0.45, 0.60, 0.75, 0.85, 0.95),
            0.300: (0.70, 0.80, 0.86, 0.90, 0.93, 0.98)}, 300.0


def scene_for(volume_fraction, number=1000):
    scene = granjax.Scene().replace(
        particles={"number": number, "volume_fraction": volume_fraction, "seed": 5,
                   "placement": "cubic" if volume_fraction > LATTICE_ABOVE else "random"},
        contact={"restitution": 1.0, "contact_time": 1e-3})
    p = scene.particles
    unit = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, 1.0, p.volume_fraction))
    return scene.replace(particles={"temperature": (FREQUENCY_TIMES_CONTACT / 1e-3 / unit) ** 2})


def cool(scene, restitution, collisions_per_particle):
    """Scaled-time cooling of one member per restitution; returns per-segment series [S, M]."""
    p = scene.particles
    members = len(restitution)
    integrator, states, neighbors, params = sweep.prepare_ensemble(scene, np.zeros(members), p.temperature)
    f0 = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, p.temperature, p.volume_fraction))
    melt = 20.0 if p.placement == "cubic" else 3.0  # collisions per particle of elastic equilibration
    states, neighbors = runner.equilibrate(scene, integrator, states, neighbors, duration=melt / f0)
    law = SpringDashpot.from_restitution(np.asarray(restitution, float), scene.contact.contact_time,
                                         clamp_calibrated=scene.contact.clamp_calibrated)
    params = Parameters(contact=law, strength=jnp.zeros(members))
    series = {k: [] for k in ("collisions_per_particle", "shear_mode", "density_mode", "dispersion", "cooling")}
    cells = max(2, int(round((p.number / 8.0) ** (1.0 / 3.0))))
    done = np.zeros(members)
    while done.min() < collisions_per_particle:
        states = integrator.initialize(states, neighbors, params)
        states, neighbors, rec = simulate(integrator, states, neighbors, params, records=1,
                                          record_every=SEGMENT, records_per_block=1)
        positions, velocities = np.asarray(states.position), np.asarray(states.velocity)
        done = 2.0 * np.asarray(states.collisions) / p.number
        temperature = rec["temperature"][:, -1]
        series["collisions_per_particle"].append(done)
        series["shear_mode"].append(structure.shear_mode(positions, velocities, p.box_side))
        series["density_mode"].append(structure.density_mode(positions, p.box_side))
        series["dispersion"].append([structure.count_dispersion(x, p.box_side, cells) for x in positions])
        series["cooling"].append(temperature / p.temperature)
        scale = jnp.sqrt(p.temperature / jnp.asarray(temperature))[:, None, None]
        states = states.set(velocity=states.velocity * scale)
    return {k: np.asarray(v) for k, v in series.items()}


def growth_rate(s, amplitude, number):
    """Slope of ln A against s over the linear growth: from the first A > 2 to the first A above
    N/96, where the wave's flow speed U reaches half the thermal speed (A = 1 + N U^2/(24 T_g));
    beyond it the wave saturates. Returns (slope, standard error from the scatter), NaN where the
    window holds fewer than 5 points."""
    start = np.argmax(amplitude > 2.0) if np.any(amplitude > 2.0) else len(s)
    above = np.flatnonzero(amplitude[start:] > number / 96.0)
    stop = start + (above[0] if above.size else len(s) - start)
    if stop - start < 5:
        return float("nan"), float("nan")
    (slope, _), cov = np.polyfit(s[start:stop], np.log(amplitude[start:stop]), 1, cov=True)
    return float(slope), float(np.sqrt(cov[0, 0]))


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    densities, target = design(quick)
    results, start = {}, time.perf_counter()
    for nu, restitution in densities.items():
        scene = scene_for(nu)
        results[nu] = (scene, restitution, cool(scene, restitution, target))
    wall = time.perf_counter() - start
    write_h5(out / "instability.h5", results, wall, quick, target)
    return report(out, results, wall, quick, target)


def report(out, results, wall, quick, target):
    numbers = summarise(results, wall, quick, target, out)
    plot(out / "instability.png", results)
    write_results(out / "instability.json", numbers)
    return numbers


def reanalyse(out):
    """Tables and plot again from the HDF5 data of an earlier run in ``out`` (no simulation)."""
    out = pathlib.Path(out)
    with h5py.File(out / "instability.h5", "r") as f:
        results = {float(name[3:]): (granjax.Scene.from_dict(json.loads(g.attrs["scene"])),
                                     tuple(g["restitution"][()]), {k: g[k][()] for k in g if k != "restitution"})
                   for name, g in f.items()}
        run_info = dict(f.attrs)
    return report(out, results, run_info["wall_seconds"], bool(run_info["quick"]), run_info["collisions_per_particle"])


def summarise(results, wall, quick, target, out):
    numbers = {"quick": quick, "wall_seconds": wall, "collisions_per_particle": target, "densities": {}}
    rows, agree = [], {"shear": [], "density": []}
    for nu, (scene, restitution, series) in results.items():
        p = scene.particles
        l_opt = float(theory.optical_length(nu, p.box_side, p.radius))
        r_cl, r_sh = (float(v) for v in theory.instability_restitution(l_opt))
        entry = {"optical_length": l_opt, "r_cl": r_cl, "r_sh": r_sh, "box_side": p.box_side, "members": []}
        s = series["collisions_per_particle"]
        quarter = slice(3 * len(s) // 4, None)
        for m, r in enumerate(restitution):
            rate, rate_error = growth_rate(s[:, m], series["shear_mode"][:, m], p.number)
            predicted = (r_sh**2 - r**2) / 3.0 if np.isfinite(r_sh) else float("nan")
            shear_end = float(series["shear_mode"][quarter, m].mean())
            density_end = float(series["density_mode"][quarter, m].mean())
            dispersion_end = float(series["dispersion"][quarter, m].mean())
            row = {"restitution": r, "shear_mode_last_quarter": shear_end, "density_mode_last_quarter": density_end,
                   "dispersion_last_quarter": dispersion_end, "shear_growth_per_collision": rate,
                   "shear_growth_error": rate_error, "shear_growth_predicted": predicted,
                   "below_r_sh": bool(r < r_sh), "below_r_cl": bool(r < r_cl)}
            entry["members"].append(row)
            row.update(shear_grew=bool(shear_end > SHEAR_GROWN), density_grew=bool(density_end > DENSITY_GROWN))
            agree["shear"].append(row["shear_grew"] == row["below_r_sh"])
            agree["density"].append(row["density_grew"] == row["below_r_cl"])
            rows.append(f"| {nu} | {l_opt:.3f} | {r_cl:.2f} | {r_sh:.2f} | {r:.2f} | {shear_end:.3g} "
                        f"({'grows' if row['shear_grew'] else 'stable'}) | {rate:.3f} +- {rate_error:.3f} | "
                        f"{predicted:.3f} | {density_end:.3g} ({'grows' if row['density_grew'] else 'stable'}) | "
                        f"{dispersion_end:.2f} |")
        numbers["densities"][str(nu)] = entry
    lines = [
        "# Instabilities of the homogeneous cooling state (thesis Table 4.4)", "",
        f"Mode: {'quick' if quick else 'full'}; N = 1000, no long-range forces, periodic, f0_E t_c = "
        f"{FREQUENCY_TIMES_CONTACT}, {target:g} collisions per particle in Haff's scaled time (velocities "
        f"rescaled to T_g(0) every {SEGMENT} steps), {wall:.0f} s wall on this machine.", "",
        "A_shear and S(k) are the amplitudes of the box's longest shear and density waves (1 without "
        "correlations), averaged over the last quarter of the run; the growth of ln A_shear per collision is "
        "fitted from A = 2 to A = N/96 (flow speed half the thermal speed; beyond it the wave saturates) and set beside linear hydrodynamics, (r_sh^2 - r^2)/3 (module docstring); "
        "Var/mean is the count dispersion on a grid of ~8 particles per cell.", "",
        "| nu | l_opt | r_cl (thesis formula) | r_sh | r | A_shear (verdict) | d ln A/ds measured | predicted | S(k_min) (verdict) "
        "| Var/mean |",
        "|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        f"Verdicts: a shear wave counts as grown when A_shear > {SHEAR_GROWN:g} (its flow speed about a third of the "
        f"thermal speed at N = 1000), a density wave when S(k) > {DENSITY_GROWN:g} (the uncorrelated-gas level, which "
        "the homogeneous excluded-volume gas stays well below). The shear verdict agrees with r < r_sh for "
        f"{sum(agree['shear'])} of {len(agree['shear'])} runs, the density verdict with r < r_cl for "
        f"{sum(agree['density'])} of {len(agree['density'])}. The fitted slopes' errors come from the scatter of "
        "autocorrelated points and are understated; the predicted slope uses elastic-limit transport and no "
        "finite-size or nonlinear correction.", "",
        "Thesis Table 4.4 (N = 1000): nu = 0.076: r_sh = 0.70, no r_cl; 0.152: r_cl = 0.48, r_sh = 0.89; "
        "0.300: r_cl = 0.83, r_sh = 0.95; the thesis ran no simulation of these thresholds (its attractive runs "
        "at nu = 0.152 clustered at r = 0.85 > r_cl, which it attributes to the attraction).",
    ]
    write_summary(out / "instability.md", lines)
    return numbers


def write_h5(path, results, wall, quick, target):
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        f.attrs.update({"wall_seconds": wall, "quick": quick, "collisions_per_particle": target})
        for nu, (scene, restitution, series) in results.items():
            group = f.create_group(f"nu_{nu}")
            group.attrs["scene"] = json.dumps(scene.to_dict())
            group["restitution"] = np.asarray(restitution)
            for key, value in series.items():
                group[key] = value
    tmp.replace(path)


def plot(path, results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(results), figsize=(6 * len(results), 8), squeeze=False)
    for column, (nu, (scene, restitution, series)) in enumerate(results.items()):
        p = scene.particles
        r_cl, r_sh = (float(v) for v in theory.instability_restitution(
            theory.optical_length(nu, p.box_side, p.radius)))
        s = series["collisions_per_particle"]
        for m, r in enumerate(restitution):
            color = f"C{m}"
            axes[0, column].semilogy(s[:, m], series["shear_mode"][:, m], "-", color=color, label=f"r = {r:.2f}")
            if np.isfinite(r_sh) and r < r_sh:
                start = np.argmax(series["shear_mode"][:, m] > 3.0)
                line = 3.0 * np.exp((r_sh**2 - r**2) / 3.0 * (s[:, m] - s[start, m]))
                axes[0, column].semilogy(s[start:, m], line[start:], ":", color=color, lw=0.8)
            axes[1, column].semilogy(s[:, m], series["density_mode"][:, m], "-", color=color, label=f"r = {r:.2f}")
        axes[0, column].set(xlabel="collisions per particle s", ylabel="A_shear (1 = no correlation)",
                            title=f"nu = {nu}: shear wave k = 2 pi/L (r_sh = {r_sh:.2f}; dotted linear theory)")
        axes[1, column].set(xlabel="collisions per particle s", ylabel="S(k = 2 pi/L)",
                            title=f"nu = {nu}: density wave (r_cl = {r_cl:.2f})")
        axes[0, column].legend(fontsize=8)
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "instability", run, argv)


if __name__ == "__main__":
    configure_cpu()
    main()
