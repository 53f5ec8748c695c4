"""Non-gravitating rings of different dissipation: thesis Figs 5.9-5.11 (energy, virial ratio,
temperature, and the variance of tau(R) against the spreading equation).

The thesis ring (N = 4728, tau_0 = 0.3, R_0 = 0.09 m, dt = 0.08 s, no self-gravity) for several
restitutions. Per run: E_tot(t)/|E_tot(0)| (Fig 5.9 left), -E_kin/E_pot (eq 5.4, Fig 5.9 right),
the temperature at the ring centre (particles within one width of R_0; eq 5.2 and the dispersion
about the Kepler flow, Fig 5.10), and the radial variance (eq 5.24) against viscous time (eq 5.25
from the measured central dispersion, k_nu = 0.15) beside the solutions of eq 5.16 from the
drawn initial profile (Fig 5.11).

    python -m experiments.ring_viscous [--quick] [--out experiments/out/ring_viscous]

Quick: r in {1.0, 0.6, 0.29}, 0.05 T_Kep (10^4 steps) with the thesis's contacts: the pipeline,
not the physics (a ring spreads over orbits; over a twentieth of one the width only breathes
epicyclically). Full: the thesis's seven restitutions over 6 T_Kep with the softened contacts of
:mod:`experiments.ring_gravity` (t_c = 40 s, dt = 0.8 s; 1.2e5 steps, ~10 min per run on 2 CPU
cores; the thesis's contacts would need 1.2e6).
"""

import pathlib
import time

import h5py
import numpy as np

from experiments.common import main_for, save_figure, write_results
from experiments.ring_gravity import SOFT_CONTACT, SOFT_STEP
from granjax import rings
from granjax.runtime.host import configure_cpu
from granjax.theory import spreading

SETS = [(0.0, 0.0), (1.5, 0.0), (1.5, 1.0)]


def central_annulus(position, central, ring_radius, width):
    distance = rings.cylindrical(position, np.zeros_like(position), central.centre)[0]
    return np.abs(distance - ring_radius) < width


def one_run(restitution, orbits, softened):
    scene = rings.thesis_ring(restitution=restitution)
    if softened:
        scene = scene.replace(contact_time=SOFT_CONTACT, time_step=SOFT_STEP)
    start = time.perf_counter()
    run = rings.prepare_ring(scene)
    records, snapshots, _ = rings.run_ring(run, orbits * scene.kepler_period, record_every=200, snapshots=10)
    central = scene.central
    energy = records["kinetic_energy"][0] + records["external_energy"][0] + records["elastic_energy"][0]
    temperature, dispersion, variance = [], [], []
    for _, position, velocity in snapshots:
        inside = central_annulus(position[0], central, scene.ring_radius, scene.width)
        temperature.append(rings.ring_temperature(velocity[0][inside]))
        dispersion.append(rings.kepler_dispersion(position[0][inside], velocity[0][inside], central))
        variance.append(rings.radial_moments(position[0], central)[2] / scene.ring_radius**2)
    times = np.array([t for t, _, _ in snapshots])
    omega = 2.0 * np.pi / scene.kepler_period
    theta = spreading.viscous_time(times, np.array(dispersion), scene.ring_radius, omega)
    return scene, {
        "orbits": records.time / scene.kepler_period, "energy_ratio": energy / abs(energy[0]),
        "virial": -records["kinetic_energy"][0] / records["external_energy"][0],
        "snapshot_orbits": times / scene.kepler_period, "temperature": np.array(temperature),
        "dispersion": np.array(dispersion), "variance": np.array(variance), "theta": theta,
        "collisions": int(records["collisions"][0, -1]), "wall_seconds": time.perf_counter() - start,
        "initial_position": snapshots[0][1][0],
    }


def theory_variance(scene, position, theta_max):
    """V(theta) of eq 5.16 for each (alpha, beta) of SETS, from the drawn initial tau(R)."""
    edges = np.linspace(0.8, 1.2, 401)
    x = 0.5 * (edges[1:] + edges[:-1])
    tau0 = rings.optical_depth(position, scene.particle_radius, scene.central, scene.ring_radius * edges**2)
    theta = np.linspace(0.0, max(theta_max, 1e-6), 21)
    return theta, {s: np.array([spreading.radial_moments(x, t, edges)[2] for t in
                                spreading.spread(tau0, edges, theta, alpha=s[0], beta=s[1]).optical_depth])
                   for s in SETS}


def run(out, quick=False, restitutions=None, orbits=None):
    """Quick: the thesis contacts; full: the softened ones (``restitutions``, ``orbits`` override)."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    restitutions = restitutions or ((1.0, 0.6, 0.29) if quick else (1.0, 0.9, 0.8, 0.66, 0.6, 0.45, 0.29))
    orbits = orbits or (0.05 if quick else 6.0)
    results, numbers = {}, {"quick": quick, "orbits": orbits, "softened": not quick, "runs": {}}
    for r in restitutions:
        scene, res = one_run(r, orbits, softened=not quick)
        results[r] = res
        numbers["runs"][str(r)] = {
            "energy_change": float(res["energy_ratio"][-1] - res["energy_ratio"][0]),
            "virial_min": float(res["virial"].min()), "virial_max": float(res["virial"].max()),
            "temperature_ratio": float(res["temperature"][-1] / res["temperature"][0]),
            "dispersion_ratio": float(res["dispersion"][-1] / res["dispersion"][0]),
            "variance_ratio": float(res["variance"][-1] / res["variance"][0]), "theta_end": float(res["theta"][-1]),
            "collisions": res["collisions"], "wall_seconds": res["wall_seconds"]}
    theta, predicted = theory_variance(scene, results[restitutions[0]]["initial_position"],
                                       max(float(res["theta"][-1]) for res in results.values()))
    numbers["theory_variance_ratio"] = {f"{a},{b}": float(v[-1] / v[0]) for (a, b), v in predicted.items()}
    write(out, numbers, results, theta, predicted)
    return numbers


def write(out, numbers, results, theta, predicted):
    tmp = out / "ring_viscous.h5.tmp"
    with h5py.File(tmp, "w") as f:
        for r, res in results.items():
            g = f.create_group(f"restitution_{r}")
            for key, value in res.items():
                if isinstance(value, np.ndarray):
                    g[key] = value
        for (a, b), v in predicted.items():
            f[f"theory/alpha_{a}_beta_{b}"] = v
        f["theory/theta"] = theta
    tmp.replace(out / "ring_viscous.h5")
    write_results(out / "ring_viscous.json", numbers)
    lines = ["# Non-gravitating rings (thesis Figs 5.9-5.11)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; thesis ring, N = 4728, {numbers['orbits']} T_Kep "
             "per run, no self-gravity" + (f", softened contacts t_c = {SOFT_CONTACT:g} s, dt = {SOFT_STEP:g} s "
                                           "(see experiments/ring_gravity.py's contact check)."
                                           if numbers.get("softened") else "."), "",
             "| r | E_tot change / abs(E_tot(0)) per T_Kep | -E_kin/E_pot range | T_g ratio (eq 5.2, centre) | "
             "Kepler dispersion ratio | V ratio | theta at end | collisions |", "|---|---|---|---|---|---|---|---|"]
    for r, d in numbers["runs"].items():
        lines.append(f"| {r} | {d['energy_change'] / numbers['orbits']:.2e} | {d['virial_min']:.4f}-{d['virial_max']:.4f} | "
                     f"{d['temperature_ratio']:.3f} | {d['dispersion_ratio']:.3f} | {d['variance_ratio']:.3f} | "
                     f"{d['theta_end']:.2e} | {d['collisions']} |")
    lines += ["", "Eq 5.16 from the same initial profile, V(theta_end)/V(0): " + ", ".join(
        f"alpha, beta = {k}: {v:.4f}" for k, v in numbers["theory_variance_ratio"].items()), "",
        "Beside the thesis: it finds -E_kin/E_pot = 0.5 with an oscillation of period T_Kep (larger for r = 1), "
        "0.025 % of the energy lost per orbit at r = 0.45 (ours is a colder ring, heights and random velocities "
        "being our choice, so fewer and gentler collisions), temperatures rising faster the less dissipative the "
        "ring, and measured variances that grow faster than eq 5.16 predicts at short viscous times.",
        "Quick mode runs a twentieth of an orbit: the variance there is epicyclic breathing (random velocities "
        "sigma ~ Omega h make radial excursions ~ sigma/Omega), not viscous spreading, and the collision counts "
        "are small; the full mode is the comparison."]
    (out / "ring_viscous.md").write_text("\n".join(lines) + "\n")
    plot(out / "ring_viscous.png", results, theta, predicted)


def plot(path, results, theta, predicted):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    for r, res in results.items():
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
    for ax in axes.flat:
        ax.legend(fontsize=6)
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "ring_viscous", run, argv)


if __name__ == "__main__":
    configure_cpu()
    main()
