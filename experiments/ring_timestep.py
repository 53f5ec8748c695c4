"""Time step against close encounters in a ring: thesis Figs 5.3 and 5.4 (eq 5.9, the energy watchdog).

Fig 5.3: the time step eq 5.9 asks for (z = 100) against the distance, for two ring particles with
c_e = -2e5 and -2e8 and for a particle and the central body, beside the thesis's dt = 0.08 s and
its 0.11 s / 6.06 s at contact with bodies of radius 0.001 / 0.02. Fig 5.4: the same ring with
the two central radii and c_e = -2e8, dt = 0.08 s, plus one particle that falls onto the body
(dropped from R_0/3 with 5 % of the circular speed; the thesis's failing particle came from its
ring dynamics, which a short run does not wait for). With a_c = 0.001 the soft contact cannot
hold the particle, it reaches the point mass and the kinetic energy jumps; the watchdog stops
that run and the advisor refuses it beforehand. With a_c = 0.02 the particle bounces.

    python -m experiments.ring_timestep [--quick] [--out experiments/out/ring_timestep]

Quick: 30 ring particles, direct self-gravity; full: 500 ring particles, flat HLC (H = 4).
"""

import pathlib
import time

import h5py
import numpy as np

from experiments.common import main_for, save_figure, stamp_machine, write_results, write_summary
from granjax import rings
from granjax.dynamics.simulation import EnergyRunaway, EnergyWatchdog
from granjax.dynamics.timestep import central_closest_approach, encounter_time
from granjax.runtime.host import configure_cpu

CENTRAL_RADII = (0.001, 0.02)


def plunge(central_radius, quick, watchdog):
    scene = rings.thesis_ring(number=30 if quick else 500, optical_depth=0.01 if quick else 0.1,
                              central_radius=central_radius, self_gravity=-2e8,
                              long_range="direct" if quick else "hlc", contact_search="all_pairs" if quick else "cells")
    drop = scene.ring_radius / 3.0
    start = np.asarray(scene.central.centre) + np.array([0.0, -drop, 0.0])
    speed = 0.05 * float(scene.central.kepler_speed(drop))
    run = rings.prepare_ring(scene, check_time_step=False, extra=(start[None], np.array([[speed, 0.0, 0.0]])))
    fall = 0.5 * np.pi * np.sqrt(drop**3 / (2.0 * scene.central_parameter))
    try:
        records, snapshots, _ = rings.run_ring(run, 1.5 * fall, record_every=25, snapshots=15,
                                               watchdog=EnergyWatchdog() if watchdog else None)
        return scene, records, snapshots, None
    except EnergyRunaway as stop:
        return scene, None, None, str(stop)


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    thesis = rings.thesis_ring()
    a = thesis.particle_radius
    numbers = {"quick": quick, "contact_limit": {}, "runs": {}}
    for radius in CENTRAL_RADII:
        scene = thesis.replace(central_radius=radius, self_gravity=-2e8)
        closest = central_closest_approach(scene.central, float(scene.law.natural_frequency), a, scene.ring_radius)
        try:
            advice = f"accepted, dt <= {scene.advise():.3g} s"
        except ValueError as refusal:
            advice = f"refused: {refusal}"
        numbers["contact_limit"][str(radius)] = {
            "eq_5_9_at_contact": float(encounter_time(scene.central_parameter, 1.0, a + radius) / 100),
            "closest_approach": closest, "advisor": advice}
    numbers["self_gravity_limit_at_contact"] = {
        str(c): float(encounter_time(6.67e-11 * -c, 2 * thesis.particle_mass, 2 * a) / 100) for c in (-2e5, -2e8)}
    curves = {}
    for radius in CENTRAL_RADII:
        start = time.perf_counter()
        scene, records, _, _ = plunge(radius, quick, watchdog=False)
        _, _, _, stopped = plunge(radius, quick, watchdog=True)
        ratio = records["kinetic_energy"][0] / records["kinetic_energy"][0, 0]
        period = scene.kepler_period
        curves[radius] = (records.time / period, ratio)
        numbers["runs"][str(radius)] = {
            "max_kinetic_ratio": float(np.nanmax(ratio)), "final_kinetic_ratio": float(ratio[-1]),
            "finite": bool(np.all(np.isfinite(ratio))), "watchdog": stopped or "ran to the end",
            "wall_seconds": time.perf_counter() - start}
    write(out, numbers, curves, thesis)
    return numbers


def write(out, numbers, curves, thesis):
    tmp = out / "ring_timestep.h5.tmp"
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        for radius, (orbits, ratio) in curves.items():
            g = f.create_group(f"central_radius_{radius}")
            g["time_over_kepler_period"], g["kinetic_energy_ratio"] = orbits, ratio
    tmp.replace(out / "ring_timestep.h5")
    write_results(out / "ring_timestep.json", numbers)
    c = numbers["contact_limit"]
    lines = ["# Time step and close encounters in a ring (thesis Figs 5.3, 5.4, eq 5.9)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; thesis ring values, G M_c = 1.14e-10 m^3/s^2 (derived), "
             "dt = 0.08 s, c_e = -2e8.", "",
             "| quantity | ours | thesis |", "|---|---|---|",
             f"| eq 5.9 dt at contact, a_c = 0.001 | {c['0.001']['eq_5_9_at_contact']:.3g} s | 0.11 s |",
             f"| eq 5.9 dt at contact, a_c = 0.02 | {c['0.02']['eq_5_9_at_contact']:.3g} s | 6.06 s |",
             f"| eq 5.9 dt, two particles at contact, c_e = -2e5 / -2e8 | "
             f"{numbers['self_gravity_limit_at_contact']['-200000.0']:.3g} / {numbers['self_gravity_limit_at_contact']['-200000000.0']:.3g} s | "
             "above 0.08 s (Fig 5.3) |"]
    for radius in CENTRAL_RADII:
        r = numbers["runs"][str(radius)]
        lines.append(f"| a_c = {radius}: max E_kin/E_kin(0) | {r['max_kinetic_ratio']:.3g} | "
                     f"{'jumps by orders of magnitude at 0.38 T_Kep' if radius == 0.001 else 'stays ~1'} |")
    lines += ["", "Why eq 5.9 at contact is not enough: with a_c = 0.001 it allows dt = 0.11 s > 0.08 s, yet the run "
              "fails. A particle falling onto the body reaches its surface at ~4e-4 m/s, and inside it gravity "
              "(growing as 1/r^2 towards the point mass) outgrows the soft contact spring: there is no turning point "
              f"(closest approach {c['0.001']['closest_approach']:.3g} m), the particle reaches the singular centre. "
              f"With a_c = 0.02 the spring turns it round at {c['0.02']['closest_approach']:.4g} m.", "",
              f"Advisor, a_c = 0.001: {c['0.001']['advisor']}", "",
              f"Advisor, a_c = 0.02: {c['0.02']['advisor']}", "",
              f"Watchdog, a_c = 0.001: {numbers['runs']['0.001']['watchdog']}", "",
              f"Watchdog, a_c = 0.02: {numbers['runs']['0.02']['watchdog']}", "",
              "Where we differ: the thesis's failing particle came out of the ring's own evolution at 0.38 T_Kep; we "
              "drop one on purpose, so our jump comes at the free-fall time from R_0/3 (~0.02 T_Kep)."]
    write_summary(out / "ring_timestep.md", lines)
    plot(out / "ring_timestep.png", curves, thesis)


def plot(path, curves, thesis):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    r = np.geomspace(1e-4, 0.1, 200)
    for c, style in ((-2e5, "--"), (-2e8, ":")):
        left.loglog(r, encounter_time(6.67e-11 * -c, 2 * thesis.particle_mass, r) / 100, "k" + style, label=f"pp, c_e = {c:g}")
    left.loglog(r, encounter_time(thesis.central_parameter, 1.0, r) / 100, "k-.", label="particle-body")
    left.axhline(0.08, color="C3", label="dt = 0.08 s")
    for radius in CENTRAL_RADII:
        left.axvline(thesis.particle_radius + radius, color="C0", lw=0.8)
    left.axvline(2 * thesis.particle_radius, color="C2", lw=0.8)
    left.set(xlabel="distance r [m]", ylabel="dt of eq 5.9, z = 100 [s]", title="Fig 5.3")
    left.legend(fontsize=7)
    for radius, (orbits, ratio) in curves.items():
        right.semilogy(orbits, ratio, label=f"a_c = {radius}")
    right.set(xlabel="t / T_Kep", ylabel="E_kin(t)/E_kin(0)", title="Fig 5.4 (watchdog off)")
    right.legend()
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "ring_timestep", run, argv)


if __name__ == "__main__":
    configure_cpu()
    main()
