"""Self-gravitating rings: thesis Figs 5.12-5.15 (virial ratio, temperature, tau(R), variance,
clustering and moonlets), with and without mutual gravity.

The thesis ring (N = 4728, tau_0 = 0.3, R_0 = 0.09 m) with the thesis's contacts (t_c = 8 s,
dt = 0.08 s) over 2.9 T_Kep, the time of Figs 5.13-5.15. Self-gravity (the direct sum: exact, and
on one core faster than flat HLC m+q at this N, 1.5x an evaluation and 1.8x a step at K = 24,
measured; HLC's error in this ring is :mod:`experiments.ring_methods`'s subject) is an impulse
every K = 24 steps (r-RESPA, :mod:`granjax.dynamics.integrator`; the outer step
1.92 s, the longest within the advisor's t_c/4 in a ring). ``kick_check``: the strongest case with
K = 1 and K = 24 from the same state, time per step and the deviation.
Runs, the thesis's (sec 5.4): r = 1.0, 0.9, 0.85 and 0.6 without self-gravity and with
c_e = -2e5 (Figs 5.12-5.14), and c_e = -2e8 at r = 1.0 (Fig 5.15's elastic cluster). Each run is
its own H5MD file with a checkpoint (``OUT/runs/NAME.h5``, wall times in ``OUT/walls.json``):
rerunning the script resumes unfinished runs and reuses finished ones, and two drivers on one
``OUT`` share the runs. What softened contacts (t_c = 40 s, used before) change is measured in
:mod:`experiments.ring_viscous`.

    python -m experiments.ring_gravity [--quick] [--runs NAME ...] [--out experiments/out/ring_gravity]

Quick: N = 600, 0.02 T_Kep, r = 0.6 with and without c_e = -2e5 and
r = 1.0 with c_e = -2e8 (the pipeline, not the physics).
"""

import json
import pathlib
import time

import h5py
import numpy as np

from experiments.common import (
    main_for, run_members, save_figure, stage_wall, stamp_machine, write_results, write_summary
)
from granjax import rings
from granjax.io.h5md import read_records, read_snapshots
from granjax.runtime.host import configure_cpu

KICK_EVERY = 24
RECORD_EVERY = 5 * KICK_EVERY  # records fall on outer steps
RUNS = {  # name: (restitution, c_e), in the order they run: the pairs the figures compare first
    "r0.9_ce0": (0.9, 0.0), "r0.9_ce-2e5": (0.9, -2e5), "r0.6_ce0": (0.6, 0.0), "r0.6_ce-2e5": (0.6, -2e5),
    "r1.0_ce-2e8": (1.0, -2e8), "r1.0_ce0": (1.0, 0.0), "r0.85_ce0": (0.85, 0.0), "r0.85_ce-2e5": (0.85, -2e5),
    "r1.0_ce-2e5": (1.0, -2e5),
}
QUICK_RUNS = ("r0.6_ce0", "r0.6_ce-2e5", "r1.0_ce-2e8")


def scene_for(restitution, self_gravity, quick):
    gravity = {} if self_gravity == 0.0 else dict(self_gravity=self_gravity, long_range="direct",
                                                  long_range_every=KICK_EVERY)
    return rings.thesis_ring(number=600 if quick else 4728, restitution=restitution, **gravity)


def analyse(scene, records, snapshots):
    """The figures' quantities of one run."""
    central = scene.central
    kinetic = records["kinetic_energy"][0]
    potential = records["external_energy"][0] + records["potential_energy"][0]
    edges = scene.ring_radius * np.linspace(0.9, 1.1, 41) ** 2  # x = sqrt(R / R_0) in [0.9, 1.1]
    temperature, dispersion, variance, largest = [], [], [], []
    for _, position, velocity in snapshots:
        distance = rings.cylindrical(position[0], velocity[0], central.centre)[0]
        inside = np.abs(distance - scene.ring_radius) < scene.width
        temperature.append(rings.ring_temperature(velocity[0][inside]))
        dispersion.append(rings.kepler_dispersion(position[0][inside], velocity[0][inside], central))
        variance.append(rings.radial_moments(position[0], central)[2] / scene.ring_radius**2)
        sizes = rings.moonlets(position[0], scene.particle_radius)
        largest.append(sizes[0] if len(sizes) else 1)
    final = snapshots[-1][1][0]
    sizes = rings.moonlets(final, scene.particle_radius)
    return {
        "orbits": records.time / scene.kepler_period, "virial": -kinetic / potential,
        "energy_ratio": (kinetic + potential + records["elastic_energy"][0]) / abs(kinetic[0] + potential[0]),
        "snapshot_orbits": np.array([t for t, _, _ in snapshots]) / scene.kepler_period,
        "temperature": np.array(temperature), "dispersion": np.array(dispersion), "variance": np.array(variance),
        "largest_cluster": np.array(largest), "cluster_sizes": np.asarray(sizes, dtype=int),
        "x_edges": np.sqrt(edges / scene.ring_radius),
        "tau_initial": rings.optical_depth(snapshots[0][1][0], scene.particle_radius, central, edges),
        "tau_final": rings.optical_depth(final, scene.particle_radius, central, edges),
        "final_position": final, "collisions": int(records["collisions"][0, -1]),
    }


def kick_check(quick, steps=10 * RECORD_EVERY):
    """The strongest gravity (c_e = -2e8, r = 1) with the self-gravity every step and every
    K = 24 steps from the same state: time per step (after compilation) and the deviation."""
    rows, finals = {}, {}
    for every in (1, KICK_EVERY):
        scene = scene_for(1.0, -2e8, quick).replace(long_range_every=every)
        run = rings.prepare_ring(scene)
        rings.run_ring(run, RECORD_EVERY * scene.time_step, record_every=RECORD_EVERY, snapshots=1)  # compile
        start = time.perf_counter()
        records, kept, _ = rings.run_ring(run, (RECORD_EVERY if quick else steps) * scene.time_step,
                                          record_every=RECORD_EVERY, snapshots=1)
        (_, p0, v0), (_, p1, v1) = kept
        finals[every] = p1[0]
        rows[f"K = {every}"] = {"seconds_per_step": (time.perf_counter() - start) / int(records.step[-1]),
                                "dispersion": float(rings.kepler_dispersion(p1[0], v1[0], scene.central)),
                                "potential_energy": float(records["potential_energy"][0, -1])}
    exact, split = rows["K = 1"], rows[f"K = {KICK_EVERY}"]
    return {"rows": rows, "speed_ratio": exact["seconds_per_step"] / split["seconds_per_step"],
            "dispersion_deviation": split["dispersion"] / exact["dispersion"] - 1.0,
            "potential_deviation": split["potential_energy"] / exact["potential_energy"] - 1.0,
            "max_position_deviation_diameters": float(np.max(np.abs(finals[KICK_EVERY] - finals[1]))
                                                      / (2.0 * scene.particle_radius))}


def run(out, quick=False, names=None):
    """The runs ``names`` (default: all of RUNS, or QUICK_RUNS), each resumed or reused from ``out``."""
    out = pathlib.Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    orbits = 0.02 if quick else 2.9
    names = tuple(names or (QUICK_RUNS if quick else RUNS))
    scenes = {name: scene_for(*RUNS[name], quick) for name in names}
    members = [(name, out / "runs" / f"{name}.h5", scene.to_scene(duration=orbits * scene.kepler_period,
                                                                            record_every=RECORD_EVERY),
                f"{name}, {orbits:g} T_Kep") for name, scene in scenes.items()]
    walls = run_members(out / "walls.json", members)
    results, numbers = {}, {"quick": quick, "orbits": orbits, "contact_time": next(iter(scenes.values())).contact_time,
                            "time_step": next(iter(scenes.values())).time_step, "kick_every": KICK_EVERY, "runs": {}}
    for name, path, run_scene, _ in members:
        scene, (restitution, self_gravity) = scenes[name], RUNS[name]
        records, snapshots = read_records(path, scene.number), read_snapshots(path)
        res = results[name] = analyse(scene, records, snapshots)
        numbers["runs"][name] = {
            "restitution": restitution, "self_gravity": self_gravity,
            "wall_seconds": stage_wall(walls, [name], run_scene.integration.duration),
            "steps": int(records.step[-1]),
            "virial_min": float(res["virial"].min()), "virial_max": float(res["virial"].max()),
            "virial_mean": float(rings.virial_ratio(records["kinetic_energy"][0],
                                                    records["external_energy"][0] + records["potential_energy"][0])),
            "energy_change": float(res["energy_ratio"][-1] - res["energy_ratio"][0]),
            "temperature_ratio": float(res["temperature"][-1] / res["temperature"][0]),
            "dispersion_ratio": float(res["dispersion"][-1] / res["dispersion"][0]),
            "variance_ratio": float(res["variance"][-1] / res["variance"][0]),
            "largest_cluster_initial": int(res["largest_cluster"][0]), "largest_cluster": int(res["largest_cluster"][-1]),
            "particles_in_clusters": int(res["cluster_sizes"].sum()), "clusters": int(len(res["cluster_sizes"])),
            "collisions": res["collisions"]}
        if self_gravity:
            toomre, hill = gravity_strength(scene, res["dispersion"][-1])
            numbers["runs"][name].update(toomre_final=toomre, hill_ratio=hill,
                                         toomre_initial=gravity_strength(scene, res["dispersion"][0])[0])
    checks = out / "runs" / "kick_check.json"
    if not checks.exists():
        checks.write_text(json.dumps(kick_check(quick)))
    numbers["kick_check"] = json.loads(checks.read_text())
    write(out, numbers, results, next(iter(scenes.values())))
    return numbers


def gravity_strength(scene, dispersion):
    """How strong the self-gravity is (not stated in the thesis, derived here): Toomre's
    Q = sigma Omega / (3.36 k Sigma) at the ring centre (Sigma = tau_0 m / (pi a^2), sigma the
    dispersion about the Kepler flow; Q < ~2 lets self-gravity wakes form) and the Hill radius of
    two touching grains in diameters, r_H / 2a = R_0 (2 m k / (3 G M_c))^(1/3) / 2a (below ~0.7
    tides pull any aggregate apart)."""
    omega = 2.0 * np.pi / scene.kepler_period
    surface_density = scene.optical_depth * scene.particle_mass / (np.pi * scene.particle_radius**2)
    toomre = np.sqrt(dispersion) * omega / (3.36 * scene.strength * surface_density)
    hill = scene.ring_radius * (2.0 * scene.particle_mass * scene.strength / (3.0 * scene.central_parameter)) ** (1 / 3)
    return float(toomre), float(hill / (2.0 * scene.particle_radius))


def write(out, numbers, results, scene):
    tmp = out / "ring_gravity.h5.tmp"
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        for name, res in results.items():
            g = f.create_group(name)
            for key, value in res.items():
                g[key] = value
    tmp.replace(out / "ring_gravity.h5")
    write_results(out / "ring_gravity.json", numbers)
    write_summary(out / "ring_gravity.md", summary(numbers, scene))
    plot(out / "ring_gravity.png", results, scene)


def summary(numbers, scene):
    lines = ["# Self-gravitating rings (thesis Figs 5.12-5.15)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; thesis ring N = {scene.number}, tau_0 = 0.3, "
             f"{numbers['orbits']} T_Kep; the thesis's contacts t_c = {numbers['contact_time']:.3g} s, dt = "
             f"{numbers['time_step']:g} s; self-gravity (direct sum) kicked every "
             f"{numbers['kick_every']} steps.", "",
             "| run | r | c_e | -E_kin/E_pot range (mean) | T_g ratio (eq 5.2) | Kepler dispersion ratio | V ratio | "
             "largest cluster (start -> end) | particles in clusters (end) | collisions | wall s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, d in numbers["runs"].items():
        lines.append(f"| {name} | {d['restitution']} | {d['self_gravity']:g} | {d['virial_min']:.4f}-{d['virial_max']:.4f} "
                     f"({d['virial_mean']:.4f}) | {d['temperature_ratio']:.3f} | {d['dispersion_ratio']:.3f} | "
                     f"{d['variance_ratio']:.4f} | {d['largest_cluster_initial']} -> {d['largest_cluster']} | {d['particles_in_clusters']} | "
                     f"{d['collisions']} | {d['wall_seconds']:.0f} |")
    if "kick_check" in numbers:
        k, every = numbers["kick_check"], numbers["kick_every"]
        split = k["rows"][f"K = {every}"]["seconds_per_step"]
        lines += ["", f"Outer kicks (c_e = -2e8, r = 1): every step {1e3 * k['rows']['K = 1']['seconds_per_step']:.1f} ms "
                  f"per step, every {every} steps {1e3 * split:.1f} ms ({k['speed_ratio']:.2f}x); "
                  f"Kepler dispersion deviation {k['dispersion_deviation']:.2e}, potential energy deviation "
                  f"{k['potential_deviation']:.2e}, largest position difference "
                  f"{k['max_position_deviation_diameters']:.2e} diameters."]
    lines += ["", "How strong the self-gravity is (Toomre Q at R_0 from the Kepler dispersion, start -> end; "
              "the Hill radius of two touching grains in diameters):", ""]
    lines += [f"- {name}: Q = {d['toomre_initial']:.3g} -> {d['toomre_final']:.3g}, r_H / 2a = {d['hill_ratio']:.3g}"
              for name, d in numbers["runs"].items() if "toomre_final" in d]
    lines += ["", "Beside the thesis (sec 5.4): -E_kin/E_pot stays at 0.5 with self-gravity too (Fig 5.12 left); at "
              "r = 0.9 the gravitating ring heats faster than the non-gravitating one, about as fast as the elastic "
              "ring (Fig 5.12 right); gravitating rings spread faster, a larger variance of tau(R) (Fig 5.13); with "
              "c_e = -2e5 clusters form at r = 0.6 but not at r = 0.85 (Fig 5.14), and an elastic ring clusters "
              "with c_e = -2e8 (Fig 5.15). Toomre's Q and the Hill ratio above say how strong our self-gravity is: "
              "aggregates of touching grains survive the tides only where r_H/2a is above ~0.7, and self-gravity "
              "wakes need Q below ~2."]
    return "\n".join(lines) + "\n"


def plot(path, results, scene):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 9))
    for name, res in results.items():
        axes[0, 0].plot(res["orbits"], res["virial"], label=name)
        axes[0, 1].plot(res["snapshot_orbits"], res["temperature"] / res["temperature"][0], "o-", label=f"{name} eq 5.2")
        axes[0, 1].plot(res["snapshot_orbits"], res["dispersion"] / res["dispersion"][0], "s:", label=f"{name} Kepler")
        centres = 0.5 * (res["x_edges"][1:] + res["x_edges"][:-1])
        axes[0, 2].plot(centres, res["tau_final"], "o-", ms=3, label=name)
        axes[1, 0].plot(res["snapshot_orbits"], res["variance"], "o-", label=name)
    first = next(iter(results.values()))
    centres = 0.5 * (first["x_edges"][1:] + first["x_edges"][:-1])
    axes[0, 2].plot(centres, first["tau_initial"], "k-", label="initial")
    axes[0, 0].set(xlabel="t / T_Kep", ylabel="-E_kin / E_pot", title="Fig 5.12 left (eq 5.4)")
    axes[0, 1].set(xlabel="t / T_Kep", ylabel="T(t) / T(0) at R_0", title="Fig 5.12 right")
    axes[0, 2].set(xlabel="x = sqrt(R / R_0)", ylabel="tau", title="Fig 5.13 left (final)")
    axes[1, 0].set(xlabel="t / T_Kep", ylabel="V (R_0^2)", title="Fig 5.13 right")
    for ax in axes[0].tolist() + [axes[1, 0]]:
        ax.legend(fontsize=6)
    centre = np.asarray(scene.central.centre)
    for ax, name in zip(axes[1, 1:], [n for n in ("r0.6_ce-2e5", "r1.0_ce-2e8") if n in results]):
        position = results[name]["final_position"] - centre
        ax.scatter(position[:, 0], position[:, 1], s=0.2, c="k")
        ax.set(aspect="equal", title=f"Fig 5.14/5.15: {name} at the end", xlabel="x (m)", ylabel="y (m)")
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "ring_gravity", run, argv,
        lambda parser: parser.add_argument("--runs", dest="names", nargs="+", choices=list(RUNS),
                                           help="a subset of the runs (default: all)"))


if __name__ == "__main__":
    configure_cpu()
    main()
