"""Non-gravitating rings of different dissipation: thesis Figs 5.9-5.11 (energy, virial ratio,
temperature, and the variance of tau(R) against the spreading equation).

The thesis ring (N = 4728, tau_0 = 0.3, R_0 = 0.09 m, no self-gravity) with the thesis's contacts
(t_c = 8 s, dt = 0.08 s) for several restitutions. Per run: E_tot(t)/|E_tot(0)| (Fig 5.9 left),
-E_kin/E_pot (eq 5.4, Fig 5.9 right), the temperature at the ring centre (particles within one
width of R_0; eq 5.2 and the dispersion about the Kepler flow, Fig 5.10) and its radial profile
T_g(R), and the radial variance (eq 5.24) against viscous time (eq 5.25 from the measured central
dispersion, k_nu = 0.15) beside the solutions of eq 5.16 from the drawn initial profile (Fig 5.11).

    python -m experiments.ring_viscous [--quick] [--out experiments/out/ring_viscous]

Quick: r in {1.0, 0.29}, 0.02 T_Kep (4000 steps): the pipeline, not the physics (a ring spreads
over orbits; over a fiftieth of one the width only breathes epicyclically). Full: the thesis's
seven restitutions over 6 T_Kep (1.19e6 steps each), and, to measure what the softened contacts
of earlier ring runs change (t_c = 40 s, dt = 0.8 s), r = 1.0, 0.6 and 0.29 with
those over 3 T_Kep, beside the thesis-contact runs at 3 T_Kep. Each full-mode run is its own
H5MD file with a checkpoint (``OUT/members/``, wall times in ``OUT/walls.json``): a killed
driver continues where it stopped, and two drivers on one ``OUT`` share the runs.
"""

import pathlib
import time

import h5py
import numpy as np

from experiments.common import (
    main_for, run_members, save_figure, stage_wall, stamp_machine, write_results, write_summary
)
from experiments.ring_gravity import analyse
from granjax import rings
from granjax.io.h5md import read_records, read_snapshots
from granjax.runtime.host import configure_cpu
from granjax.theory import spreading

SETS = [(0.0, 0.0), (1.5, 0.0), (1.5, 1.0)]
SOFT_CONTACT, SOFT_STEP = 40.0, 0.8  # the softened contacts of earlier ring runs: 5x t_c, 10x dt
THESIS_RESTITUTIONS = (1.0, 0.9, 0.8, 0.66, 0.6, 0.45, 0.29)
SOFTENED_RESTITUTIONS, SOFTENED_ORBITS = (1.0, 0.6, 0.29), 3.0
THESIS_LOSS_PER_ORBIT = 2.5e-4  # sec 5.3: the fraction of the energy lost in the first T_Kep at r = 0.45
RECORD_EVERY, SNAPSHOTS = 200, 10
# eq 5.16 is solved to this viscous time at most: the grid x in [0.8, 1.2] holds the spreading
# ring to about there, and an explicit solve to the elastic ring's theta ~ 20 would take ~1e7 steps
THETA_MAX = 0.1


def ring_scene(restitution, softened=False):
    """The thesis ring at ``restitution``, with the thesis's contacts or the softened ones."""
    scene = rings.thesis_ring(restitution=restitution)
    return scene.replace(contact_time=SOFT_CONTACT, time_step=SOFT_STEP) if softened else scene


def temperature_profile(position, velocity, central, edges):
    """(T_g of eq 5.2, dispersion about the Kepler flow) [m^2/s^2] in the annuli ``edges`` [m]
    (NaN where an annulus holds fewer than 10 grains)."""
    distance = rings.cylindrical(position, velocity, central.centre)[0]
    profile = np.full((2, len(edges) - 1), np.nan)
    for k, (inner, outer) in enumerate(zip(edges[:-1], edges[1:])):
        inside = (distance >= inner) & (distance < outer)
        if inside.sum() >= 10:
            profile[:, k] = (rings.ring_temperature(velocity[inside]),
                             rings.kepler_dispersion(position[inside], velocity[inside], central))
    return profile


def measure(scene, records, snapshots, wall):
    """Figs 5.9-5.11's quantities of one run (:func:`experiments.ring_gravity.analyse`, the
    viscous time of eq 5.25 and the temperature profile T_g(R) at the first and last snapshot)."""
    res = analyse(scene, records, snapshots)
    omega = 2.0 * np.pi / scene.kepler_period
    times = res["snapshot_orbits"] * scene.kepler_period
    res["theta"] = spreading.viscous_time(times, res["dispersion"], scene.ring_radius, omega)
    edges = scene.ring_radius + scene.width * np.linspace(-3.0, 3.0, 25)
    res["profile_radius"] = 0.5 * (edges[1:] + edges[:-1])
    for name, (_, position, velocity) in (("initial", snapshots[0]), ("final", snapshots[-1])):
        res[f"profile_{name}"] = temperature_profile(position[0], velocity[0], scene.central, edges)
    res["initial_position"] = snapshots[0][1][0]
    res["collision_series"] = np.asarray(records["collisions"][0])
    res["wall_seconds"] = wall
    return res


def quick_run(restitution, orbits):
    """One run kept in memory, with the thesis's contacts."""
    scene = ring_scene(restitution)
    start = time.perf_counter()
    records, snapshots, _ = rings.run_ring(rings.prepare_ring(scene), orbits * scene.kepler_period,
                                           record_every=RECORD_EVERY, snapshots=SNAPSHOTS)
    return scene, measure(scene, records, snapshots, time.perf_counter() - start)


def member_runs(out, restitutions, orbits):
    """The full mode's runs, each checkpointed in ``out/members/`` (see the module doc):
    {(restitution, softened): (scene, measurements)}."""
    folder = out / "members"
    folder.mkdir(parents=True, exist_ok=True)
    span = min(orbits, SOFTENED_ORBITS)
    plan = [(r, False, orbits) for r in restitutions] + [(r, True, span) for r in SOFTENED_RESTITUTIONS
                                                          if r in restitutions]
    members = []
    for r, softened, length in plan:
        scene = ring_scene(r, softened)
        key = f"{'softened' if softened else 'thesis'}_r{r:g}"
        members.append((key, folder / f"{key}.h5", scene.to_scene(
            duration=length * scene.kepler_period, record_every=RECORD_EVERY, snapshots=SNAPSHOTS),
            f"r = {r:g}, {'softened' if softened else 'thesis'} contacts, {length:g} T_Kep"))
    walls = run_members(out / "walls.json", members)
    results = {}
    for (r, softened, _), (key, path, run_scene, _) in zip(plan, members):
        scene = ring_scene(r, softened)
        records, snapshots = read_records(path, scene.number), read_snapshots(path)
        results[(r, softened)] = scene, measure(scene, records, snapshots,
                                                stage_wall(walls, [key], run_scene.integration.duration))
    return results


def at_orbits(res, orbits):
    """The energy change, central temperature ratio and variance ratio of a run at ``orbits``."""
    k = int(np.argmin(np.abs(res["orbits"] - orbits)))
    s = int(np.argmin(np.abs(res["snapshot_orbits"] - orbits)))
    return {"orbits": float(res["orbits"][k]), "energy_change": float(res["energy_ratio"][k] - res["energy_ratio"][0]),
            "temperature_ratio": float(res["temperature"][s] / res["temperature"][0]),
            "dispersion_ratio": float(res["dispersion"][s] / res["dispersion"][0]),
            "variance_ratio": float(res["variance"][s] / res["variance"][0]),
            "collisions": int(res["collision_series"][k])}


def theory_variance(scene, position, theta_max):
    """V(theta) of eq 5.16 for each (alpha, beta) of SETS, from the drawn initial tau(R), to
    ``theta_max`` or THETA_MAX, whichever is smaller."""
    edges = np.linspace(0.8, 1.2, 401)
    x = 0.5 * (edges[1:] + edges[:-1])
    tau0 = rings.optical_depth(position, scene.particle_radius, scene.central, scene.ring_radius * edges**2)
    theta = np.linspace(0.0, min(max(theta_max, 1e-6), THETA_MAX), 21)
    return theta, {s: np.array([spreading.radial_moments(x, t, edges)[2] for t in
                                spreading.spread(tau0, edges, theta, alpha=s[0], beta=s[1]).optical_depth])
                   for s in SETS}


def run(out, quick=False, restitutions=None, orbits=None):
    """Quick: in memory; full: the checkpointed member runs (``restitutions``, ``orbits`` override)."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    restitutions = restitutions or ((1.0, 0.29) if quick else THESIS_RESTITUTIONS)
    orbits = orbits or (0.02 if quick else 6.0)
    if quick:
        runs = {(r, False): quick_run(r, orbits) for r in restitutions}
    else:
        runs = member_runs(out, restitutions, orbits)
    scene = runs[(restitutions[0], False)][0]
    results = {r: res for (r, softened), (_, res) in runs.items() if not softened}
    numbers = {"quick": quick, "orbits": orbits, "kepler_period": scene.kepler_period, "contact_time": scene.contact_time, "time_step": scene.time_step,
               "runs": {}, "softened": {}}
    for r, res in results.items():
        numbers["runs"][f"{r:g}"] = {
            "energy_change_per_orbit": float(res["energy_ratio"][-1] - res["energy_ratio"][0]) / res["orbits"][-1],
            "virial_min": float(res["virial"].min()), "virial_max": float(res["virial"].max()),
            "virial_mean": float(res["virial"].mean()), "temperature_ratio": float(res["temperature"][-1] / res["temperature"][0]),
            "dispersion_ratio": float(res["dispersion"][-1] / res["dispersion"][0]),
            "variance_ratio": float(res["variance"][-1] / res["variance"][0]), "theta_end": float(res["theta"][-1]),
            "collisions": res["collisions"], "wall_seconds": res["wall_seconds"],
            "steps": int(round(res["orbits"][-1] * scene.kepler_period / scene.time_step))}
    span = min(orbits, SOFTENED_ORBITS)
    numbers["softened_orbits"] = span
    for (r, softened), (soft_scene, res) in runs.items():
        if softened and r in results:
            numbers["softened"][f"{r:g}"] = {
                "softened": {**at_orbits(res, span), "wall_seconds": res["wall_seconds"],
                             "contact_time": soft_scene.contact_time, "time_step": soft_scene.time_step},
                "thesis_contacts": at_orbits(results[r], span)}
    # the thesis quotes the loss over the first orbital period
    first = min(1.0, orbits)
    numbers["loss_per_orbit_r045"] = (-at_orbits(results[0.45], first)["energy_change"] / first
                                      if 0.45 in results else None)
    theta, predicted = theory_variance(scene, results[restitutions[0]]["initial_position"],
                                       max(float(res["theta"][-1]) for res in results.values()))
    numbers["theory_variance_ratio"] = {f"{a},{b}": float(v[-1] / v[0]) for (a, b), v in predicted.items()}
    numbers["theory_theta"] = float(theta[-1])
    for r, res in results.items():  # eq 5.16 at each run's own final viscous time, where solved
        end = float(res["theta"][-1])
        numbers["runs"][f"{r:g}"]["theory_variance_ratio_at_end"] = {
            f"{a},{b}": float(np.interp(end, theta, v) / v[0]) if end <= theta[-1] else None
            for (a, b), v in predicted.items()}
    write(out, numbers, results, theta, predicted)
    return numbers


def write(out, numbers, results, theta, predicted):
    tmp = out / "ring_viscous.h5.tmp"
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        for r, res in results.items():
            g = f.create_group(f"restitution_{r:g}")
            for key, value in res.items():
                if isinstance(value, np.ndarray):
                    g[key] = value
        for (a, b), v in predicted.items():
            f[f"theory/alpha_{a}_beta_{b}"] = v
        f["theory/theta"] = theta
    tmp.replace(out / "ring_viscous.h5")
    write_results(out / "ring_viscous.json", numbers)
    write_summary(out / "ring_viscous.md", summary(numbers))
    plot(out / "ring_viscous.png", results, theta, predicted, numbers)


def summary(numbers):
    """The markdown page: our numbers beside the thesis's sec 5.3."""
    orbits = numbers["orbits"]
    lines = ["# Non-gravitating rings (thesis Figs 5.9-5.11)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; thesis ring, N = 4728, no self-gravity, the thesis's "
             f"contacts (t_c = {numbers['contact_time']:.3g} s, dt = {numbers['time_step']:g} s), {orbits:g} T_Kep "
             "per run.", "",
             "| r | E_tot change / abs(E_tot(0)) per T_Kep | -E_kin/E_pot range | T_g ratio (eq 5.2, centre) | "
             "Kepler dispersion ratio | V ratio | theta at end | eq 5.16 V ratio there (alpha, beta = 0, 0 / 1.5, 1) | "
             "collisions | steps | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]

    def theory(d):
        at = d.get("theory_variance_ratio_at_end", {})
        if at.get("0.0,0.0") is None:
            return "beyond the solve"
        return f"{at['0.0,0.0']:.3f} / {at['1.5,1.0']:.3f}"

    for r, d in numbers["runs"].items():
        lines.append(f"| {r} | {d['energy_change_per_orbit']:.2e} | {d['virial_min']:.4f}-{d['virial_max']:.4f} | "
                     f"{d['temperature_ratio']:.3f} | {d['dispersion_ratio']:.3f} | {d['variance_ratio']:.3f} | "
                     f"{d['theta_end']:.2e} | {theory(d)} | {d['collisions']} | {d['steps']} | {d['wall_seconds']:.0f} |")
    lines += ["", f"Eq 5.16 from the same initial profile, V/V(0) at theta = {numbers['theory_theta']:.3g} (solved to "
              f"theta = {THETA_MAX:g} at most): " + ", ".join(
        f"alpha, beta = {k}: {v:.4f}" for k, v in numbers["theory_variance_ratio"].items()), ""]
    if numbers["loss_per_orbit_r045"] is not None:
        lines += [f"Energy lost over the first orbital period at r = 0.45: {100 * numbers['loss_per_orbit_r045']:.3g} % "
                  f"of |E_tot| (thesis sec 5.3: {100 * THESIS_LOSS_PER_ORBIT:.3g} %).", ""]
    if numbers["softened"]:
        lines += [f"What the softened contacts change (t_c = {SOFT_CONTACT:g} s, dt = {SOFT_STEP:g} s, used by "
                  f"earlier ring runs), the same ring at {numbers['softened_orbits']:g} T_Kep:", "",
                  "| r | contacts | E_tot change / abs(E_tot(0)) | T_g ratio | Kepler dispersion ratio | V ratio | "
                  "collisions |", "|---|---|---|---|---|---|---|"]
        for r, d in numbers["softened"].items():
            for name, label in (("thesis_contacts", "thesis (8 s)"), ("softened", f"softened ({SOFT_CONTACT:g} s)")):
                e = d[name]
                lines.append(f"| {r} | {label} | {e['energy_change']:.3e} | {e['temperature_ratio']:.3f} | "
                             f"{e['dispersion_ratio']:.3f} | {e['variance_ratio']:.3f} | {e['collisions']} |")
        lines.append("")
    lines += ["Beside the thesis: it finds -E_kin/E_pot = 0.5 with an oscillation of period T_Kep (larger for r = 1), "
              "0.025 % of the energy lost per orbit at r = 0.45, temperatures rising faster the less dissipative the "
              "ring, and measured variances that grow faster than eq 5.16 predicts at short viscous times. Our ring's "
              "heights and random velocities are our choice (the thesis does not state them: a vertically settled "
              "ring, heights of standard deviation a), so its collision rate need not be the thesis's."]
    if numbers["quick"]:
        lines += ["Quick mode runs a fiftieth of an orbit: the variance there is epicyclic breathing (random "
                  "velocities sigma ~ Omega h make radial excursions ~ sigma/Omega), not viscous spreading, and the "
                  "collision counts are small; the full mode is the comparison."]
    return "\n".join(lines) + "\n"


def plot(path, results, theta, predicted, numbers):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 8))
    for r, res in results.items():
        line, = axes[0, 2].plot(res["profile_radius"] / res["profile_radius"].mean(), res["profile_final"][1], "-",
                                label=f"r = {r}, end")
        axes[0, 2].plot(res["profile_radius"] / res["profile_radius"].mean(), res["profile_initial"][1], ":",
                        color=line.get_color())
        axes[0, 0].plot(res["orbits"], res["energy_ratio"], label=f"r = {r}")
        axes[0, 1].plot(res["orbits"], res["virial"], label=f"r = {r}")
        axes[1, 0].plot(res["snapshot_orbits"], res["temperature"] / res["temperature"][0], "o-", label=f"r = {r}, eq 5.2")
        axes[1, 0].plot(res["snapshot_orbits"], res["dispersion"] / res["dispersion"][0], "s:", label=f"r = {r}, Kepler")
        axes[1, 1].plot(res["theta"], res["variance"], "o", label=f"MD r = {r}")
    for (a, b), v in predicted.items():
        axes[1, 1].plot(theta, v, "-", label=f"eq 5.16 alpha = {a}, beta = {b}")
    axes[0, 0].set(xlabel="t / T_Kep", ylabel="E_tot / |E_tot(0)|", title="Fig 5.9 left")
    axes[0, 1].set(xlabel="t / T_Kep", ylabel="-E_kin / E_pot", title="Fig 5.9 right (eq 5.4)")
    axes[1, 0].set(xlabel="t / T_Kep", ylabel="T(t)/T(0) at R_0", title="Fig 5.10")
    axes[1, 1].set(xlabel="viscous time theta (eq 5.25)", ylabel="V (R_0^2)", title="Fig 5.11")
    axes[0, 2].set(xlabel="R / R_0", ylabel="dispersion about Kepler (m^2/s^2)", yscale="log",
                   title="Fig 5.10: T(R), start (dotted) and end")
    rs = [float(r) for r in numbers["runs"]]
    axes[1, 2].plot(rs, [max(-d["energy_change_per_orbit"], 1e-12) for d in numbers["runs"].values()], "o-",
                    label="granjax")
    axes[1, 2].plot([0.45], [THESIS_LOSS_PER_ORBIT], "r*", markersize=12, label="thesis, r = 0.45")
    axes[1, 2].set(xlabel="restitution r", ylabel="energy lost per T_Kep / |E_tot(0)|", yscale="log",
                   title="sec 5.3: dissipation per orbit")
    for ax in axes.flat:
        ax.legend(fontsize=6)
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "ring_viscous", run, argv)


if __name__ == "__main__":
    configure_cpu()
    main()
