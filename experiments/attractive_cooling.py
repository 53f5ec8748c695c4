"""Cooling of an attractive granular gas: the three regimes of thesis Figs 4.16-4.21 and 4.25.

One vmapped ensemble at nu = 0.076, periodic box, minimum-image direct sum (the thesis's
reference method): members with different attraction strengths c_e at r = 0.85 (Figs 4.16,
4.19 left) and with c_e = -2e7 at different restitutions (Figs 4.17-4.19 right, 4.21). Elastic
equilibration without long-range forces (ch 4, footnote 4), then dissipation and attraction
switch on. Measured per member: E_kin(t); f_E(t) from collision counts in windows of at least
``MIN_COLLISIONS`` collisions; the onset of the collision-frequency rise beyond the two-particle
factor 2 - exp(-x) of eq 4.27 (x = E_e/(m T_g)) and the thermal energy m T_g/E_e at which it
happens (Fig 4.18); the regime (homogeneous / inhomogeneous / agglomerate, Fig 4.20) of the
configuration after every block, from the count dispersion and the largest cluster
(:func:`granjax.analysis.structure.cooling_regime`); the quality factors q_data = E_sim/E_Haff and q_theo =
E_theo/E_Haff against t f0_E(0) (Fig 4.21); m T_g/E_e against time with Haff's law and eq 4.28
with eq 4.31 (Fig 4.25; as 2 - exp(-alpha_e x), linear for x << 1), for the thesis's alpha_e (Table 4.3) and ours
(the recorded results of experiments/barrier_sweep.py).

Beyond the thesis, the onset is set beside the Jeans criterion of the periodic box: the longest
density wave (wavelength L) of a gas with velocity variance T_g is unstable under self-attraction
when m T_g/E_e < 2a N/(pi L), i.e. k_J = sqrt(4 pi |c_e| G rho / T_g) > 2 pi / L.

    python -m experiments.attractive_cooling [--quick] [--out experiments/out/attractive_cooling]

Quick mode: N = 216, f0_E(0) t_c = 0.05 and every x(0) four times the thesis's (the small box's
Jeans threshold, m T_g/E_e ~ 6, is reached in a few Haff times), r in {0.85, 0.90, 0.95}; at
nu = 0.010 c_e = -2e7 with r = 0.85 and 0.99 (Figs 4.22, 4.25 right), at nu = 0.152 with r = 0.85
and 0.95 (Fig 4.23), each into OUT/nu_<nu>/.
Full mode: N = 1000 at the thesis's m T_g(0) = 1e-10 J and strengths, r up to 0.98, 30 Haff
times of r = 0.85 (2.6e6 steps at nu = 0.076, 1.1e6 at 0.152, 2.4e7 at 0.010: hours to a day on
one core). Each density checkpoints to OUT[/nu_<nu>]/attractive_cooling.ckpt every 5 minutes and
continues from it when run again; a density whose data OUT[/nu_<nu>]/attractive_cooling.h5 holds
is analysed again, not rerun (pass --densities to run some of them).
Both modes kick the direct sum every K steps by granjax's rule for the strongest attraction
(:func:`experiments.common.with_outer_step`: the infall speed shortens the step).
"""

import json
import pathlib

import h5py
import numpy as np

import granjax
from experiments.barrier_sweep import recorded_fit
from experiments.common import (
    densities_option, machine_line, main_for, save_figure, stamp_machine, with_outer_step, write_results
)
from experiments.repulsive_cooling import THESIS_MT0, CoolingCheckpoint, simulate_cooling
from granjax import theory
from granjax.analysis import structure
from granjax.runtime.host import configure_cpu, machine

THESIS_MEMBERS = ((0.0, 0.85), (-1e7, 0.85), (-2e7, 0.85), (-5e7, 0.85),
                  (-2e7, 0.90), (-2e7, 0.95), (-2e7, 0.98))  # (c_e, r)
SNAPSHOT_MEMBER = (-2e7, 0.90)  # the member of Fig 4.20
# the lower and higher densities of Figs 4.22 (q factors), 4.23 (onset against nu) and 4.25 right
# (nu = 0.010, r = 0.99), written to OUT/nu_<nu>/
OTHER_DENSITIES = {0.010: ((0.0, 0.85), (-2e7, 0.85), (0.0, 0.99), (-2e7, 0.99)),
                   0.152: ((-2e7, 0.85), (-2e7, 0.95))}
QUICK_SCALE = 4.0
MIN_COLLISIONS = 100  # per window: 10 % Poisson error on f_E
ONSET_SIGMAS = 3.0
MAX_SNAPSHOTS = 500  # blocks (regime snapshots) a run keeps at most: at N = 1000, 12 MB of positions


def members(quick, volume_fraction=0.076):
    """(c_e, r) of the members at one density."""
    if volume_fraction in OTHER_DENSITIES:
        return OTHER_DENSITIES[volume_fraction]
    return tuple(m for m in THESIS_MEMBERS if not (quick and m[1] > 0.95))


def snapshot_member(chosen):
    """Index of the member whose configurations are kept: Fig 4.20's, else the first attractive one."""
    return chosen.index(SNAPSHOT_MEMBER) if SNAPSHOT_MEMBER in chosen else next(i for i, m in enumerate(chosen) if m[0])


def setup(quick, volume_fraction=0.076):
    """Scene, x(0) per member, k per member (attractive, > 0) and r per member."""
    number = 216 if quick else 1000
    scene = granjax.Scene().replace(
        particles={"number": number, "volume_fraction": volume_fraction, "seed": 23},
        contact={"restitution": 0.85, "contact_time": 1e-3},
        long_range={"method": "direct", "strength": 1e-30},
        integration={"record_every": 500, "records_per_block": 10})
    p = scene.particles
    unit = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, 1.0, p.volume_fraction))
    temperature = (0.05 / 1e-3 / unit) ** 2 if quick else THESIS_MT0 / p.mass
    scene = scene.replace(particles={"temperature": temperature})
    chosen = members(quick, volume_fraction)
    scale = QUICK_SCALE if quick else 1.0
    x0 = scale * np.array([abs(c) * granjax.forces.GRAVITATIONAL_CONSTANT * p.mass**2 / (2 * p.radius) / THESIS_MT0
                           for c, _ in chosen])
    strength = 2.0 * p.radius * x0 * temperature / p.mass
    return scene, x0, strength, np.array([r for _, r in chosen])


def jeans_threshold(scene):
    """m T_g/E_e below which a density wave of the box's length grows under self-attraction: 2a N/(pi L)."""
    p = scene.particles
    return 2.0 * p.radius * p.number / (np.pi * p.box_side)


class RegimeTracker:
    """After each block: count dispersion, largest-cluster fraction and regime of every member,
    and positions and speeds of one member (for the snapshots of Fig 4.20)."""

    def __init__(self, scene, snapshot_member):
        self.scene, self.snapshot_member = scene, snapshot_member
        self.time, self.dispersion, self.largest, self.regime, self.positions, self.speeds = [], [], [], [], [], []

    def __call__(self, states, neighbors, block_records, integrator):
        p = self.scene.particles
        cells = max(2, int(round((p.number / 8.0) ** (1.0 / 3.0))))
        positions = np.asarray(states.position)
        self.time.append(float(states.time[0]))
        self.dispersion.append([structure.count_dispersion(x, p.box_side, cells) for x in positions])
        self.largest.append([structure.clusters(x, p.box_side, 2.05 * p.radius)[1][0] / p.number for x in positions])
        self.regime.append([structure.REGIMES.index(structure.cooling_regime(x, p.box_side, p.radius))
                            for x in positions])
        self.positions.append(positions[self.snapshot_member])
        self.speeds.append(np.linalg.norm(np.asarray(states.velocity[self.snapshot_member]), axis=-1))

    FIELDS = ("time", "dispersion", "largest", "regime", "positions", "speeds")

    def arrays(self):
        return {k: np.asarray(getattr(self, k)) for k in self.FIELDS}

    def restore(self, arrays):
        """Take back the :meth:`arrays` of a checkpointed run."""
        for key in self.FIELDS:
            setattr(self, key, list(arrays[key]))


def collision_windows(collisions, minimum):
    """Record-index edges of consecutive windows holding at least ``minimum`` collisions each."""
    edges = [0]
    for i in range(1, len(collisions)):
        if collisions[i] - collisions[edges[-1]] >= minimum:
            edges.append(i)
    return np.asarray(edges)


def onset(window_time, temperature, ratio, error, prediction):
    """Time and m T_g of the first window from which f_E/f0_E stays above the two-particle factor
    by ``ONSET_SIGMAS`` errors (three windows in a row): the start of the rapid rise (Fig 4.18)."""
    t = structure.onset_time(window_time, ratio / prediction, error / prediction, sigmas=ONSET_SIGMAS)
    if np.isnan(t):
        return float("nan"), float("nan")
    return t, float(temperature[np.searchsorted(window_time, t)])


def analyse(scene, records, x0, strength, restitution, f0, alphas):
    """Windows, onsets, hump and quality factors per member; the energy-ODE predictions."""
    p = scene.particles
    n = p.number / p.box_side**3
    energy_e = np.asarray(theory.contact_energy(strength, p.mass, p.radius))
    t = records.time
    kw = dict(mass=p.mass, radius=p.radius, volume_fraction=p.volume_fraction, number=p.number)
    out = []
    for member in range(strength.size):
        temperature = records["temperature"][member]
        collisions = records["collisions"][member]
        edges = collision_windows(collisions, MIN_COLLISIONS)
        a, b = edges[:-1], edges[1:]
        counted = collisions[b] - collisions[a]
        duration = t[b] - t[a]
        mean_t = np.array([temperature[i:j + 1].mean() for i, j in zip(a, b)])
        enskog = np.asarray(theory.enskog_frequency(n, p.radius, mean_t, p.volume_fraction))
        ratio = 2.0 * counted / (p.number * duration) / enskog
        error = ratio / np.sqrt(counted)
        x = energy_e[member] / (p.mass * mean_t)
        two_particle = np.asarray(theory.attractive_correction(x))
        window_time = 0.5 * (t[a] + t[b])
        onset_t, onset_temperature = onset(window_time, mean_t, ratio, error, two_particle)
        models = {"Haff": None, "two-particle 2 - exp(-x)": theory.attractive_correction}
        for name, alpha in alphas.items():
            # eq 4.31 as 2 - exp(-alpha x): its linear form 1 + alpha x (valid for x << 1) would drive
            # T_g to zero in a finite time once x grows, the bounded form does not
            models[name] = lambda x, alpha=alpha: theory.attractive_correction(alpha * x)
        predictions = {name: np.asarray(theory.cooling_curve(
            t, float(temperature[0]), float(restitution[member]), contact_energy=float(energy_e[member]),
            correction=correction, **kw).kinetic_energy) for name, correction in models.items()}
        energy = records["kinetic_energy"][member]
        lowest = np.minimum.accumulate(energy)
        rising = np.flatnonzero(energy > 1.1 * lowest)  # the hump: E_kin 10 % above its running minimum
        hump = int(rising[0] + np.argmax(energy[rising[0]:])) if rising.size else -1
        out.append({
            "x": x, "frequency_ratio": ratio, "frequency_error": error, "two_particle": two_particle,
            "collisions": counted, "mean_temperature": mean_t, "window_time": window_time,
            "frequency": ratio * enskog, "onset_time": onset_t,
            "onset_thermal_energy": onset_temperature * p.mass / energy_e[member] if energy_e[member] > 0 else np.nan,
            "hump_time": float(t[hump]) if hump >= 0 else np.nan,
            "hump_height": float(energy[hump] / lowest[hump]) if hump >= 0 else np.nan,
            "predictions": predictions,
        })
    return out


def run(out, quick=False, haff_times=None, densities=None):
    """The whole experiment: nu = 0.076 into ``out``, the other densities into ``out/nu_<nu>``,
    and Fig 4.23 over all of them. A density whose data of the same mode are there already is
    analysed again (:func:`reanalyse`), not rerun; ``densities`` (default: all) limits the run
    to some of them (Fig 4.23 then waits for the rest)."""
    out = pathlib.Path(out)
    numbers = {}
    for nu in densities or (0.076, *OTHER_DENSITIES):
        where = _density_folder(out, nu)
        if _done(where, quick, haff_times):
            numbers[str(nu)] = reanalyse(where)
        else:
            numbers[str(nu)] = run_density(where, quick, haff_times, volume_fraction=nu)
    if all(_done(_density_folder(out, nu), quick, haff_times) for nu in (0.076, *OTHER_DENSITIES)):
        numbers["onsets"] = plot_densities(out)
    return numbers


def _density_folder(out, nu):
    """Where density ``nu``'s run lives: the thesis's nu = 0.076 in ``out``, the others below it."""
    return out if nu == 0.076 else out / f"nu_{nu}"


def _done(out, quick, haff_times):
    """Whether ``out`` holds a finished run of this mode and duration."""
    try:
        with h5py.File(pathlib.Path(out) / "attractive_cooling.h5", "r") as f:
            run_info = json.loads(f.attrs["run"])
    except (OSError, KeyError):
        return False
    return run_info["quick"] == quick and run_info.get("haff_times") == haff_times


def plot_densities(out):
    """Fig 4.23: f* (the collision frequency made dimensionless like I*) against m T_g/E_e for every
    density run under ``out``, with Haff's f*0 and the two-particle line; returns (and writes) the onsets'
    m T_g/E_e by density, r and x(0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(out)
    fig, ax = plt.subplots(figsize=(7, 5))
    onsets = {}
    for marker, nu in zip("os^D", (0.076, *OTHER_DENSITIES)):
        path = _density_folder(out, nu)
        with h5py.File(path / "attractive_cooling.h5", "r") as f:
            scene = granjax.Scene.from_dict(json.loads(f.attrs["scene"]))
            p = scene.particles
            n, g0 = p.number / p.box_side**3, float(theory.g0_contact(p.volume_fraction))
            energy = np.asarray(theory.contact_energy(f["strength"][()], p.mass, p.radius))
            for member, r in enumerate(f["restitution"][()]):
                if energy[member] == 0:
                    continue
                w = f[f"windows/member{member}"]
                scaled = p.mass * w["mean_temperature"][()] / energy[member]
                star = np.asarray(theory.dimensionless_frequency(w["frequency"][()], n, p.radius, g0, p.mass, energy[member]))
                ax.loglog(scaled, star, marker, ms=3, mfc="none",
                          label=f"nu = {p.volume_fraction}, r = {r:.2f}, x(0) = {f['x0'][member]:.3g}")
                onsets[f"nu={p.volume_fraction} r={r:.2f} x0={f['x0'][member]:.3g}"] = float(w["onset_thermal_energy"][()])
    scaled = np.logspace(-2, 2, 100)
    haff = np.asarray(theory.haff_dimensionless_frequency(scaled))
    ax.loglog(scaled, haff, "k-", label="Haff f*0")
    ax.loglog(scaled, haff * np.asarray(theory.attractive_correction(1.0 / scaled)), "k-.", label="two-particle")
    ax.set(xlabel="m T_g / E_e", ylabel="f*", title="dimensionless collision frequency (Fig 4.23)")
    ax.legend(fontsize=7)
    save_figure(fig, out / "attractive_cooling_densities.png")
    write_results(out / "attractive_cooling_onsets.json", onsets)
    return onsets


def run_density(out, quick=False, haff_times=None, volume_fraction=0.076):
    """One density into ``out``; ``haff_times`` (of r = 0.85) overrides the mode's duration."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene, x0, strength, restitution = setup(quick, volume_fraction)
    scene = with_outer_step(scene, strength)
    tracker = RegimeTracker(scene, snapshot_member(members(quick, volume_fraction)))
    checkpoint = CoolingCheckpoint(out / "attractive_cooling.ckpt")
    records, f0, _ = simulate_cooling(scene, strength, haff_times or (7.0 if quick else 30.0), restitution=restitution,
                                      on_block=tracker, checkpoint=checkpoint, max_blocks=MAX_SNAPSHOTS)
    run_info = {"wall_seconds": checkpoint.wall_s, "initial_frequency": f0, "quick": quick, "haff_times": haff_times,
                "members": members(quick, volume_fraction), "machine": machine()}
    # the raw data first: an analysis that fails must not cost the simulation
    write_h5(out / "attractive_cooling.h5", scene, records, x0, strength, restitution, tracker.arrays(), run_info)
    checkpoint.path.unlink(missing_ok=True)
    return report(out, scene, records, x0, strength, restitution, tracker.arrays(), run_info)


def reanalyse(out):
    """Tables and plots again from the HDF5 data of an earlier run in ``out`` (no simulation)."""
    out = pathlib.Path(out)
    with h5py.File(out / "attractive_cooling.h5", "r") as f:
        scene = granjax.Scene.from_dict(json.loads(f.attrs["scene"]))
        run_info = json.loads(f.attrs["run"])
        values = {k: v[()] for k, v in f["records"].items()}
        records = granjax.Records(f["time"][()], f["step"][()], values, scene.particles.number)
        snapshots = {k: v[()] for k, v in f["snapshots"].items()}
        x0, strength, restitution = (f[k][()] for k in ("x0", "strength", "restitution"))
    return report(out, scene, records, x0, strength, restitution, snapshots, run_info)


def report(out, scene, records, x0, strength, restitution, snapshots, run_info):
    quick, f0 = run_info["quick"], run_info["initial_frequency"]
    chosen = tuple(map(tuple, run_info.get("members", members(quick, scene.particles.volume_fraction))))
    alphas = {"eq 4.31, thesis alpha_e": theory.THESIS_TABLE_4_3[scene.particles.volume_fraction]["alpha_e"]}
    ours = recorded_fit(scene.particles.volume_fraction, "alpha_e")
    if ours is not None:
        alphas["eq 4.31, our alpha_e"] = ours[0]
    measured = analyse(scene, records, x0, strength, restitution, f0, alphas)
    host = run_info.get("machine")  # None for runs from before the machine record
    numbers = summarise(scene, records, x0, restitution, chosen, measured, snapshots, f0, alphas,
                        run_info["wall_seconds"], quick, out, host)
    write_analysis(out / "attractive_cooling.h5", measured)
    plot(out / "attractive_cooling.png", scene, records, chosen, measured, snapshots, f0, strength)
    plot_regimes(out / "attractive_cooling_regimes.png", scene, snapshots, snapshot_member(chosen))
    write_results(out / "attractive_cooling.json", numbers)
    return numbers


def _first(times, mask):
    hit = np.flatnonzero(mask)
    return float(times[hit[0]]) if hit.size else float("nan")


def summarise(scene, records, x0, restitution, chosen, measured, snapshots, f0, alphas, wall, quick, out, host):
    p = scene.particles
    jeans = jeans_threshold(scene)
    # the outer step's rule bounds the speeds by the initial temperature's: it holds while T_g <= T_g(0)
    heating = float(np.max(records["temperature"][:, 1:] / records["temperature"][:, :1]))
    lr = scene.long_range
    numbers = {"quick": quick, "number": p.number, "wall_seconds": wall, "steps": int(records.step[-1]),
               "initial_frequency": f0, "jeans_thermal_energy": jeans, "alpha_e": alphas, "every": lr.every,
               "largest_temperature_ratio": heating, "members": []}
    rows = []
    t = records.time
    for member, ((c_e, r), m) in enumerate(zip(chosen, measured)):
        regime = snapshots["regime"][:, member]
        first_inhomogeneous = _first(snapshots["time"], regime >= 1)
        first_agglomerate = _first(snapshots["time"], regime >= 2)
        # the homogeneous regime: before the onset (or the whole run); q at its end
        end = np.searchsorted(t, m["onset_time"]) - 1 if np.isfinite(m["onset_time"]) else len(t) - 1
        haff = m["predictions"]["Haff"]
        q = {name: float(curve[end] / haff[end]) for name, curve in m["predictions"].items() if name != "Haff"}
        q_data = float(records["kinetic_energy"][member, end] / haff[end])
        # the member without attraction at the same r carries the soft-contact offset from Haff's law
        reference = next((k for k, (c, rr) in enumerate(chosen) if c == 0 and rr == r), None)
        q_relative = (float(records["kinetic_energy"][member, end] / records["kinetic_energy"][reference, end])
                      if reference is not None else float("nan"))
        entry = {"c_e_thesis": c_e, "restitution": float(r), "x0": float(x0[member]),
                 "onset_time": m["onset_time"], "onset_thermal_energy": m["onset_thermal_energy"],
                 "first_inhomogeneous_snapshot": first_inhomogeneous, "first_agglomerate_snapshot": first_agglomerate,
                 "final_regime": structure.REGIMES[int(regime[-1])], "hump_time": m["hump_time"],
                 "hump_height": m["hump_height"], "homogeneous_end_time": float(t[end]),
                 "collisions_per_particle_homogeneous": float(t[end] * f0), "q_data": q_data,
                 "q_data_over_reference": q_relative, "q_theo": q,
                 "max_frequency_t_c": float(np.max(m["frequency"]) * scene.contact.contact_time)}
        numbers["members"].append(entry)
        rows.append(f"| {c_e:.0e} | {r:.2f} | {x0[member]:.3g} | {m['onset_time']:.3g} | "
                    f"{m['onset_thermal_energy']:.3g} | {first_inhomogeneous:.3g} | {first_agglomerate:.3g} | "
                    f"{m['hump_time']:.3g} ({m['hump_height']:.2f}x) | {entry['final_regime']} | "
                    f"{entry['max_frequency_t_c']:.2f} | {t[end] * f0:.1f} | {q_data:.3f} | {q_relative:.3f} | "
                    + " | ".join(f"{v:.3f}" for v in q.values()) + " |")
    names = [n for n in measured[0]["predictions"] if n != "Haff"]
    onsets = [(r, e["onset_thermal_energy"]) for (c, r), e in zip(chosen, numbers["members"]) if c == -2e7]
    lines = [
        "# Attractive cooling (thesis Figs 4.16-4.21, 4.25)", "",
        f"Mode: {'quick' if quick else 'full'}; N = {p.number}, nu = {p.volume_fraction}, periodic, minimum-image "
        f"direct sum kicked every {lr.every} steps, dt = t_c/50, {int(records.step[-1])} steps, {wall:.0f} s wall on "
        f"{machine_line(host) if host else 'a host not recorded'}; "
        f"f0_E(0) t_c = {f0 * scene.contact.contact_time:.3f}"
        + (f"; every x(0) = E_e/(m T_g(0)) is {QUICK_SCALE:g} times the thesis's for its c_e at m T_g(0) = 1e-10 J."
           if quick else "; the thesis's c_e at m T_g(0) = 1e-10 J."), "",
        "Per member: onset of the collision-frequency rise (f_E/f0_E above the two-particle 2 - exp(-x) by "
        f"{ONSET_SIGMAS:g} sigma, three windows of >= {MIN_COLLISIONS} collisions in a row) and m T_g/E_e there; "
        "first snapshot classified inhomogeneous / agglomerate; the kinetic-energy hump (time of the maximum "
        "after E_kin rose 10 % above its running minimum, and its height over that minimum); the largest f_E t_c; "
        "the quality factors at the end of the homogeneous regime (the onset), q_data = E_sim/E_Haff, the same over "
        "the member without attraction at the same r (which carries the soft-contact offset from Haff's law), and "
        "q_theo = E_theo/E_Haff for each theory (Fig 4.21).", "",
        "| c_e (thesis) | r | x(0) | onset t [s] | m T_g/E_e at onset | inhomogeneous from [s] | agglomerate from [s] "
        "| hump t [s] | regime at end | max f_E t_c | t f0(0) at onset | q_data | q_data / c_e = 0 member | "
        + " | ".join(f"q_theo {n}" for n in names) + " |",
        "|---" * (13 + len(names)) + "|", *rows, "",
        f"Jeans threshold of this box: m T_g/E_e = 2a N/(pi L) = {jeans:.2f}. "
        "Onset against r at c_e = -2e7 (Fig 4.18: the thesis finds it moves to lower m T_g/E_e for stronger "
        "dissipation): " + ", ".join(f"r = {r:.2f}: {e:.3g}" for r, e in onsets) + ".", "",
        "alpha_e used in eq 4.31: " + ", ".join(f"{k} = {v:.3g}" for k, v in alphas.items()) + ".", "",
        *([f"Outer step: {lr.chosen}. Its rule takes the speeds of the initial temperature; the largest T_g/T_g(0) "
           f"of any member over the run is {heating:.3g}"
           + (", so the bound held throughout." if heating <= 1.0 else
              ": the gas outran the initial speeds, and the outer step exceeded the rule's bound there."), ""]
          if lr.chosen else []),
        "Thesis (N = 1000, sec 4.4.3): q_data stays ~1 (the homogeneous attractive gas cools like Haff's, less than "
        "the two-particle theory predicts, |E_eff| < |E_e|, eq 4.29), q_theo falls below 1; the maximum collision "
        "frequency is ~1/t_c for every r; after the hump a spinning agglomerate keeps a constant low energy.",
    ]
    if quick:
        lines += ["", f"The quick mode is small (N = {p.number}, L = {p.box_side / (2 * p.radius):.1f} diameters) and "
                  "its attraction four times the "
                  "thesis's: the onsets and humps are this box's, not the thesis's N = 1000 numbers."]
    (out / "attractive_cooling.md").write_text("\n".join(lines) + "\n")
    return numbers


def write_h5(path, scene, records, x0, strength, restitution, snapshots, run_info):
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        f.attrs["scene"] = json.dumps(scene.to_dict())
        f.attrs["run"] = json.dumps(run_info)
        f["time"], f["step"] = records.time, records.step
        for name in ("kinetic_energy", "temperature", "collisions", "potential_energy"):
            f[f"records/{name}"] = records[name]
        f["x0"], f["strength"], f["restitution"] = x0, strength, restitution
        for key, value in snapshots.items():
            f[f"snapshots/{key}"] = value
        f["snapshots"].attrs["regimes"] = json.dumps(structure.REGIMES)
    tmp.replace(path)


def write_analysis(path, measured):
    """Add (or replace) the windows and predictions of :func:`analyse` in the run's HDF5 file."""
    with h5py.File(path, "a") as f:
        for group in ("windows", "predictions"):
            if group in f:
                del f[group]
        for member, m in enumerate(measured):
            for key, value in m.items():
                if key == "predictions":
                    for name, curve in value.items():
                        f[f"predictions/member{member}/{name.replace('/', '+')}"] = curve
                else:
                    f[f"windows/member{member}/{key}"] = value


def plot(path, scene, records, chosen, measured, snapshots, f0, strength):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = scene.particles
    energy_e = np.asarray(theory.contact_energy(strength, p.mass, p.radius))
    t = records.time
    fig, axes = plt.subplots(2, 3, figsize=(16, 9))
    for member, ((c_e, r), m) in enumerate(zip(chosen, measured)):
        color, label = f"C{member}", f"c_e = {c_e:.0e}, r = {r:.2f}"
        axes[0, 0].loglog(m["window_time"], m["frequency"], "o-", ms=2, lw=0.5, color=color, label=label)
        axes[0, 0].loglog(t[1:], np.asarray(theory.haff_frequency(t[1:], f0, r)), "-", color=color, lw=0.8)
        axes[1, 0].loglog(t[1:], records["kinetic_energy"][member, 1:] / p.number, "-", color=color, label=label)
        axes[1, 0].loglog(t[1:], m["predictions"]["two-particle 2 - exp(-x)"][1:] / p.number, "--", color=color, lw=0.8)
        haff = m["predictions"]["Haff"]
        homogeneous = t <= (m["onset_time"] if np.isfinite(m["onset_time"]) else t[-1])
        axes[1, 1].plot(t[homogeneous] * f0, records["kinetic_energy"][member, homogeneous] / haff[homogeneous],
                        "-", color=color, label=f"q_data {label}")
        axes[1, 1].plot(t[homogeneous] * f0, m["predictions"]["two-particle 2 - exp(-x)"][homogeneous] / haff[homogeneous],
                        "--", color=color, lw=0.8)
        axes[1, 2].semilogy(snapshots["time"], snapshots["dispersion"][:, member], "o-", ms=3, color=color)
        if energy_e[member] > 0:
            scaled = p.mass * m["mean_temperature"] / energy_e[member]
            axes[0, 1].loglog(scaled, m["frequency_ratio"], "o", ms=3, color=color, label=label)
            axes[0, 2].loglog(t[1:], p.mass * records["temperature"][member, 1:] / energy_e[member], "-", color=color)
            for name, style in (("Haff", ":"), ("eq 4.31, thesis alpha_e", "--")):
                axes[0, 2].loglog(t[1:], m["predictions"][name][1:] / (1.5 * p.number * energy_e[member]),
                                  style, color=color, lw=0.8)
    xx = np.logspace(-2, 2, 100)
    axes[0, 1].loglog(1 / xx, np.asarray(theory.attractive_correction(xx)), "k--", label="2 - exp(-E_e/mT) (eq 4.27)")
    axes[0, 1].axvline(jeans_threshold(scene), color="grey", lw=0.8, label="Jeans threshold of the box")
    axes[0, 0].set(xlabel="t [s]", ylabel="f_E [1/s]", title="collision frequency (Figs 4.16, 4.17; lines Haff)")
    axes[0, 1].set(xlabel="m T_g / E_e", ylabel="f_E / f0_E(T_g)", title="frequency over Enskog (Figs 4.17, 4.18)")
    axes[0, 2].set(xlabel="t [s]", ylabel="m T_g / E_e", title="order parameter (Fig 4.25; dotted Haff, dashed eq 4.31)")
    axes[1, 0].set(xlabel="t [s]", ylabel="E_kin/N [J]", title="kinetic energy (Fig 4.19; dashed two-particle)")
    axes[1, 1].set(xlabel="t f0_E(0)", ylabel="E / E_Haff", title="q_data (solid), q_theo (dashed), homogeneous (Fig 4.21)")
    axes[1, 2].set(xlabel="t [s]", ylabel="Var(n)/<n> on the grid", title="count dispersion (1 = Poisson): regime detector")
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].legend(fontsize=7)
    save_figure(fig, path)


def plot_regimes(path, scene, snapshots, member):
    """Fig 4.20: the snapshot member in each regime, seen along z, grey level = speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    regime = snapshots["regime"][:, member]
    picks = []  # the first homogeneous, the middle inhomogeneous and the last agglomerate snapshot
    for wanted, where in zip(range(len(structure.REGIMES)), (0.0, 0.5, 1.0)):
        hit = np.flatnonzero(regime == wanted)
        picks.append(int(hit[int(round(where * (hit.size - 1)))]) if hit.size else None)
    fig, axes = plt.subplots(1, 3, figsize=(13, 5))
    side = scene.particles.box_side
    for ax, name, pick in zip(axes, structure.REGIMES, picks):
        ax.set(aspect="equal", xlim=(0, side), ylim=(0, side), xticks=[], yticks=[])
        if pick is None:
            ax.set_title(f"{name}: not reached")
            continue
        x = np.mod(snapshots["positions"][pick], side)
        ax.scatter(x[:, 0], x[:, 1], s=12, c=snapshots["speeds"][pick], cmap="gray")
        ax.set_title(f"{name}, t = {snapshots['time'][pick]:.3g} s")
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "attractive_cooling", run, argv, densities_option((0.076, *OTHER_DENSITIES)))


if __name__ == "__main__":
    configure_cpu()
    main()
