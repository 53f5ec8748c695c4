"""Cooling of a repulsive granular gas: thesis Figs 4.7-4.9 and the Arrhenius plot of Fig 4.11.

One vmapped ensemble, one member per repulsion strength (the thesis's c_b, scaled to our initial
temperature so that the order parameter x = E_b/(m T_g) starts where the thesis's does), nu =
0.076, r = 0.85, periodic box, minimum-image direct sum (the thesis's reference method).
Elastic equilibration without long-range forces (thesis ch 4, footnote 4), then dissipation and
repulsion switch on. Measured: E_kin(t), f_E(t) from collision counts in windows, the dissipation
rate I(t) from the mechanical energy lost per window, ln(I/I0) against x and its slope alpha (eq
4.21). Predictions: the energy ODE (eq 4.18) with the two-particle factor exp(-x), with the
thesis's eq 4.25/4.26 fit and with the Debye-Hueckel screened barrier (no fitted parameter).

    python -m experiments.repulsive_cooling [--quick] [--out experiments/out/repulsive_cooling]
    python -m experiments.repulsive_cooling --thesis-size [--haff-times 10 30 100] [--numbers 1000 5832]

Quick mode: N = 216, f0_E(0) t_c = 0.03 (a hotter start than the thesis's 0.012 so that three Haff
times fit in ~1e5 steps). Full mode: N = 1000 at the thesis's m T_g(0) = 1e-10 J, one vmapped
ensemble. Both kick the direct sum every K steps by granjax's rule for the strongest member
(:func:`experiments.common.with_outer_step`; K = 25 in quick mode, where the hot start's speed
shortens the step, 50 in full mode).

Thesis-size mode (:func:`run_thesis_size`): N = 1000 and 5832 at m T_g(0) = 1e-10 J, each c_b its
own checkpointed ``granjax.run`` (the elastic equilibration of the runner, then dissipation and
repulsion), long range by the periodic P3M at tolerance 1e-3 kicked every 25 steps (the measured
choice for these scenes: energy error 4.9e-6, ~1 ms a step at N = 5832 on one core). The run is
deepened in stages (``--haff-times``): every member reaches one stage before any goes on, and a
killed or unfinished run continues from its checkpoints when started again; each stage's
analysis is written as it completes.
"""

import json
import pathlib
import time
from dataclasses import dataclass

import h5py
import jax.numpy as jnp
import numpy as np

import granjax
from experiments.barrier_sweep import recorded_fit
from experiments.common import (
    main_for, run_members, save_figure, stack_members, stage_wall, stamp_machine, with_outer_step, write_results,
    write_summary
)
from granjax import theory
from granjax.contact import SpringDashpot
from granjax.dynamics.simulation import Progress, simulate
from granjax.forces.model import Parameters
from granjax.io.checkpoint import restore_run, save_run
from granjax.io.h5md import read_records
from granjax.runtime.host import configure_cpu
from granjax.runtime.sharding import spread_members
from granjax.studies import fitting, sweep

THESIS_STRENGTHS = (0.0, 2e7, 2e8, 2e9)  # c_b of Figs 4.7-4.9
THESIS_MT0 = 1e-10  # J
OUR_FIT = "our eq 4.25 fit (barrier_sweep)"


def setup(quick, volume_fraction=0.076, strengths=THESIS_STRENGTHS, number=None):
    """Scene, x(0) per member and k per member for the thesis's c_b values at ``volume_fraction``
    (N = 216 in quick mode, 1000 in full mode, unless ``number`` says otherwise)."""
    number = number or (216 if quick else 1000)
    scene = granjax.Scene().replace(
        particles={"number": number, "volume_fraction": volume_fraction, "seed": 11},
        contact={"restitution": 0.85, "contact_time": 1e-3},
        long_range={"method": "direct", "strength": -1e-30},
        integration={"record_every": 500, "records_per_block": 20})
    p = scene.particles
    unit = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, 1.0, p.volume_fraction))
    temperature = (0.03 / 1e-3 / unit) ** 2 if quick else THESIS_MT0 / p.mass
    scene = scene.replace(particles={"temperature": temperature})
    # the thesis's x(0) = c_b G m^2/(2a) / (m T_g(0)) at m T_g(0) = 1e-10 J, kept at our T_g(0)
    x0 = np.array([c * granjax.forces.GRAVITATIONAL_CONSTANT * p.mass**2 / (2 * p.radius) / THESIS_MT0
                   for c in strengths])
    strength = -2.0 * p.radius * x0 * temperature / p.mass
    return scene, x0, strength


@dataclass
class CoolingCheckpoint:
    """Where :func:`simulate_cooling` saves a long cooling run so that a later call with the same
    arguments continues it: the ensemble's states and lists, the records so far and the state of
    its ``on_block`` (which must then give it as ``arrays()`` and take it back by ``restore(arrays)``),
    written atomically (:func:`granjax.io.checkpoint.save_checkpoint`) after the first block
    ``every_s`` wall seconds after the last save. ``wall_s``: the wall seconds of the sittings so far,
    the current one included once the run returns."""

    path: pathlib.Path
    every_s: float = 300.0
    wall_s: float = 0.0


def simulate_cooling(scene, strength, haff_times, *, restitution=None, on_block=None, checkpoint=None,
                     max_blocks=None):
    """Elastic equilibration without long-range forces (~3 collisions per particle), then
    ``haff_times`` Haff times (of the scene's r) with dissipation and member strengths ``strength``.

    ``restitution`` gives each member its own r (default: the scene's); ``on_block(states, ...)``
    is called after each block of the cooling phase (see :class:`granjax.dynamics.simulation.Progress`);
    ``max_blocks`` lengthens the blocks so that there are at most that many; ``checkpoint`` (a
    :class:`CoolingCheckpoint`) saves the run and continues an earlier one of the same arguments.
    Returns (records from the start of cooling, f0_E(0), the Haff time scale [s]).
    """
    p = scene.particles
    begun = time.perf_counter()
    elastic = scene.replace(contact={"restitution": 1.0})
    zeros = np.zeros_like(strength)
    integrator, states, neighbors, params = sweep.prepare_ensemble(elastic, zeros, p.temperature)
    f0 = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, p.temperature, p.volume_fraction))
    c = scene.contact
    if restitution is None:
        contact = granjax.runner.parameters(scene.replace(ensemble={"members": strength.size})).contact
    else:
        contact = SpringDashpot.from_restitution(np.asarray(restitution, float), c.contact_time,
                                                 clamp_calibrated=c.clamp_calibrated)
    params = Parameters(contact=contact, strength=jnp.asarray(strength))
    tau = float(theory.haff_time_scale(f0, c.restitution))
    every = scene.integration.record_every
    records = round(haff_times * tau / integrator.time_step / every)
    per_block = scene.integration.records_per_block
    if max_blocks is not None:
        per_block = max(per_block, -(-records // max_blocks))
    identity = json.dumps({"scene": granjax.runner.identity(scene), "strength": np.asarray(strength).tolist(),
                           "restitution": None if restitution is None else np.asarray(restitution).tolist(),
                           "haff_times": haff_times, "records_per_block": per_block})
    if checkpoint is not None and checkpoint.path.exists():
        states, neighbors, meta = restore_run(checkpoint.path, integrator.search,
                                              lambda recorded: recorded == identity)
        integrator = granjax.runner.build(elastic.replace(ensemble={"members": strength.size}), states.position,
                                          checkpoint_state=meta)
        states, neighbors, params = spread_members((states, neighbors, params), strength.size)
        done = granjax.Records(meta["records/time"], meta["records/step"],
                               {k.split("/", 1)[1]: v for k, v in meta.items() if k.startswith("values/")}, p.number)
        if on_block is not None:
            on_block.restore({k.split("/", 1)[1]: v for k, v in meta.items() if k.startswith("on_block/")})
        checkpoint.wall_s = float(meta["wall_s"])
    else:
        # ~3 collisions per particle, elastic and without long-range forces
        states, neighbors = granjax.runner.equilibrate(elastic, integrator, states, neighbors, duration=3.0 / f0)
        states = integrator.initialize(states, neighbors, params)
        done = granjax.Records.from_states(states)
    callback = on_block
    if checkpoint is not None:
        callback = _Saving(checkpoint, identity, on_block, done, begun)
    remaining = records + 1 - len(done.time)
    if remaining > 0:
        _, _, rec = simulate(integrator, states, neighbors, params, records=remaining, record_every=every,
                             records_per_block=per_block, progress=Progress(on_block=callback))
        done = done.concatenate(rec)
    if checkpoint is not None:
        checkpoint.wall_s += time.perf_counter() - begun
    return done, f0, tau


class _Saving:
    """The on_block of a checkpointed :func:`simulate_cooling`: the caller's, then a save when due."""

    def __init__(self, checkpoint, identity, on_block, done, begun):
        self.checkpoint, self.identity, self.on_block, self.records = checkpoint, identity, on_block, done
        self.begun, self.saved = begun, time.perf_counter()

    def __call__(self, states, neighbors, block_records, integrator):
        if self.on_block is not None:
            self.on_block(states, neighbors, block_records, integrator)
        self.records = self.records.concatenate(block_records)
        now = time.perf_counter()
        if now - self.saved < self.checkpoint.every_s:
            return
        extra = {"records/time": self.records.time, "records/step": self.records.step,
                 "wall_s": self.checkpoint.wall_s + now - self.begun,
                 **{f"values/{k}": v for k, v in self.records.values.items()},
                 **({} if self.on_block is None else {f"on_block/{k}": v for k, v in self.on_block.arrays().items()})}
        save_run(self.checkpoint.path, states, neighbors, len(self.records.time), self.identity, integrator, extra)
        self.saved = now


def windows(records, member, count):
    """Window edges holding equal numbers of collisions (so each has the same Poisson error)."""
    c = records["collisions"][member]
    targets = np.linspace(0, c[-1], count + 1)
    edges = np.unique(np.searchsorted(c, targets).clip(0, len(c) - 1))
    return edges


def analyse(scene, records, x0, strength, f0, count=12):
    p = scene.particles
    n = p.number / p.box_side**3
    r = scene.contact.restitution
    energy_b = np.asarray(theory.contact_energy(strength, p.mass, p.radius))
    t = records.time
    out = []
    for member in range(strength.size):
        temperature = records["temperature"][member]
        mechanical = (records["kinetic_energy"][member] + records["potential_energy"][member]
                      + records["elastic_energy"][member])
        edges = windows(records, member, count)
        a, b = edges[:-1], edges[1:]
        duration = t[b] - t[a]
        counted = records["collisions"][member][b] - records["collisions"][member][a]
        mean_t = np.array([temperature[i:j + 1].mean() for i, j in zip(a, b)])
        frequency = 2.0 * counted / (p.number * duration)
        enskog = np.asarray(theory.enskog_frequency(n, p.radius, mean_t, p.volume_fraction))
        rate = (mechanical[b] - mechanical[a]) / duration
        haff_rate = np.asarray(theory.dissipation_rate(enskog, p.number, r, p.mass, mean_t))
        x = energy_b[member] / (p.mass * mean_t)
        out.append({"x": x, "frequency_ratio": frequency / enskog, "dissipation_ratio": rate / haff_rate,
                    "collisions": counted, "mean_temperature": mean_t, "window_time": 0.5 * (t[a] + t[b])})
    predictions = {}
    kw = dict(mass=p.mass, radius=p.radius, volume_fraction=p.volume_fraction, number=p.number)
    delta, epsilon = theory.barrier_fit_parameters(p.volume_fraction)
    models = {
        "two-particle exp(-x)": theory.repulsive_correction,
        "thesis eq 4.25/4.26": lambda x: theory.quadratic_barrier_correction(x, delta, epsilon),
        "Debye-Hueckel screened": lambda x: theory.screened_correction(x, p.volume_fraction),
        "Haff": None,
    }
    ours = recorded_fit(p.volume_fraction, "delta", "epsilon")
    if ours is not None:  # the improved prediction of Fig 4.14 with parameters we fitted ourselves
        models[OUR_FIT] = lambda x: theory.quadratic_barrier_correction(x, *ours)
    t0 = records["temperature"][:, 0]
    for member in range(strength.size):
        for name, correction in models.items():
            curve = theory.cooling_curve(t, float(t0[member]), r, contact_energy=float(energy_b[member]),
                                         correction=correction, **kw)
            predictions[(member, name)] = np.asarray(curve.kinetic_energy)
    return out, predictions


def run(out, quick=False, *, number=None, strengths=THESIS_STRENGTHS, haff_times=None):
    """The experiment into ``out``; ``number``, ``strengths`` (thesis c_b) and ``haff_times``
    override the mode's N, members and duration (e.g. the N = 1000 run of Fig 4.9 left)."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene, x0, strength = setup(quick, strengths=strengths, number=number)
    scene = with_outer_step(scene, strength)
    start = time.perf_counter()
    records, f0, tau = simulate_cooling(scene, strength, haff_times or (3.0 if quick else 10.0))
    wall = time.perf_counter() - start
    return report(out, scene, records, x0, strength, f0, wall, "quick" if quick else "full",
                  f"minimum-image direct sum kicked every {scene.long_range.every} steps")


def report(out, scene, records, x0, strength, f0, wall, mode, method):
    """Analyse ``records`` (members = ``strength``) and write the h5, png, json and md into ``out``."""
    measured, predictions = analyse(scene, records, x0, strength, f0)
    numbers = summarise(scene, records, x0, measured, predictions, wall, mode, method, out)
    write_h5(out / "repulsive_cooling.h5", scene, records, x0, strength, measured, predictions)
    plot(out / "repulsive_cooling.png", scene, records, x0, measured, predictions)
    write_results(out / "repulsive_cooling.json", numbers)
    return numbers


# the measured choice for the ch. 4 scenes (benchmarks/results/multiple_time_step.json)
THESIS_SIZE_LONG_RANGE = {"method": "p3m", "tolerance": 1e-3, "every": 25}


def stage_duration(scene, haff_times):
    """(f0_E(0) [1/s] at the scene's initial temperature, ``haff_times`` Haff times [s])."""
    p = scene.particles
    f0 = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, p.temperature, p.volume_fraction))
    return f0, haff_times * float(theory.haff_time_scale(f0, scene.contact.restitution))


def member_scene(scene, strength, f0, duration):
    """The runner's scene of one member: ~3 collisions per particle elastic and without long-range
    forces, then ``duration`` seconds of dissipation with the repulsion ``strength`` (k of eq 2.1)."""
    long_range = ({**THESIS_SIZE_LONG_RANGE, "strength": float(strength)} if strength != 0.0
                  else {"method": "none", "strength": 0.0})
    return scene.replace(long_range=long_range,
                         integration={"equilibration": 3.0 / f0, "duration": duration})


def run_thesis_size(out, *, numbers=(1000, 5832), haff_times=(10.0, 30.0, 100.0), strengths=THESIS_STRENGTHS):
    """Figs 4.7-4.9 and 4.11 at the thesis's N and temperature, deepened stage by stage.

    ``out/N{number}/member{k}.h5`` are the members' H5MD files (their ``.ckpt`` checkpoints let a
    killed run go on); after every stage each N's analysis is rewritten in ``out/N{number}/`` and
    Fig 4.9 left (both N on one panel) in ``out/repulsive_cooling_sizes.png``. ``out/walls.json``
    holds each member's accumulated wall time and simulated duration. Drivers started on the same
    ``out`` (one a core, say) share the members: each runs those no other holds.
    """
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    walls_path = out / "walls.json"
    numbers_out = {}
    for stage in haff_times:
        for number in numbers:
            scene, x0, strength = setup(False, strengths=strengths, number=number)
            f0, duration = stage_duration(scene, stage)
            folder = out / f"N{number}"
            folder.mkdir(exist_ok=True)
            keys = [f"N{number}/member{k}" for k in range(strength.size)]
            walls = run_members(walls_path, [(keys[k], folder / f"member{k}.h5", member_scene(scene, s, f0, duration),
                                              f"c_b = {strengths[k]:g}") for k, s in enumerate(strength)])
            records = stack_members([read_records(folder / f"member{k}.h5", number) for k in range(strength.size)],
                                    until=duration)
            wall = stage_wall(walls, keys, duration)
            method = (f"periodic P3M (tolerance {THESIS_SIZE_LONG_RANGE['tolerance']:g}, kicked every "
                      f"{THESIS_SIZE_LONG_RANGE['every']} steps)")
            numbers_out[number] = report(folder, scene, records, x0, strength, f0, wall,
                                         f"thesis size, {stage:g} Haff times", method)
            write_results(folder / f"stage_{stage:g}_haff_times.json", numbers_out[number])
        # every size reported so far, not only this driver's: drivers may be given different --numbers
        plot_sizes(out / "repulsive_cooling_sizes.png",
                   sorted((f for f in out.glob("N*") if (f / "repulsive_cooling.h5").exists()), key=lambda f: int(f.name[1:])))
    return numbers_out


def arrhenius_points(measured, x_max=10.0):
    """The points of the Arrhenius plot (Fig 4.11): x, ln(I/I0) and sigma(ln I) of every window
    of the members with a barrier (``measured``: per member, the windows of :func:`analyse`) with
    0 < x <= ``x_max`` (the default keeps windows with enough collisions)."""
    xs, ys, es = [], [], []
    for m in measured:
        keep = (m["x"] > 0) & (m["x"] <= x_max) & (m["dissipation_ratio"] > 0)
        xs += list(m["x"][keep])
        ys += list(np.log(m["dissipation_ratio"][keep]))
        # sigma(ln I) ~ sqrt(2/C): Poisson count, times sqrt(2) for the spread of the energy lost per collision
        es += list(np.sqrt(2.0 / m["collisions"][keep]))
    return xs, ys, es


def recorded_arrhenius_slope(directory, x_max):
    """(alpha, error) of eq 4.21 fitted to the windows with x <= ``x_max`` of the run recorded in
    ``directory`` (its repulsive_cooling.h5): the slope of two runs over the same x range."""
    with h5py.File(pathlib.Path(directory) / "repulsive_cooling.h5", "r") as f:
        measured = [{k: v[()] for k, v in f[f"windows/member{member}"].items()} for member in range(f["x0"].size)]
    return fitting.arrhenius_slope(*arrhenius_points(measured, x_max))


def summarise(scene, records, x0, measured, predictions, wall, mode, method, out):
    p = scene.particles
    rows, numbers = [], {"members": []}
    names = ["Haff", "two-particle exp(-x)", "thesis eq 4.25/4.26", "Debye-Hueckel screened"]
    names += [name for name in (OUR_FIT,) if (0, name) in predictions]
    xs, ys, es = arrhenius_points(measured)
    for member, m in enumerate(measured):
        final = records["kinetic_energy"][member, -1]
        ratios = {name: final / predictions[(member, name)][-1] for name in names}
        numbers["members"].append({"x0": float(x0[member]), "x_end": float(m["x"][-1]),
                                   "collisions": float(m["collisions"].sum()),
                                   "final_energy_over_prediction": {k: float(v) for k, v in ratios.items()}})
        rows.append(f"| {x0[member]:.4g} | {m['x'][-1]:.3g} | {m['collisions'].sum():.0f} | "
                    + " | ".join(f"{v:.3f}" for v in ratios.values()) + " |")
    alpha, alpha_error = fitting.arrhenius_slope(xs, ys, es) if xs else (np.nan, np.nan)
    # the slope the thesis's own eq 4.25 + 4.26 gives over the same windows and weights: alpha
    # falls with the x range fitted (epsilon > 0), so this is the like-for-like thesis value
    delta, epsilon = theory.barrier_fit_parameters(p.volume_fraction)
    curve = np.log(np.asarray(theory.quadratic_barrier_correction(np.asarray(xs), delta, epsilon))) if xs else []
    alpha_thesis_here = fitting.arrhenius_slope(xs, curve, es)[0] if xs else np.nan
    numbers.update({"alpha": alpha, "alpha_error": alpha_error, "alpha_thesis_eq_4_25_same_windows": alpha_thesis_here,
                    "x_max_fitted": float(max(xs)) if xs else np.nan, "wall_seconds": wall, "mode": mode,
                    "method": method, "steps": int(records.step[-1]), "duration_s": float(records.time[-1]),
                    "number": p.number})
    thesis = theory.THESIS_TABLE_4_2[0.076]
    lines = [
        "# Repulsive cooling (thesis Figs 4.7-4.9, 4.11)", "",
        f"Mode: {mode}; N = {p.number}, nu = {p.volume_fraction}, r = {scene.contact.restitution}, "
        f"periodic, {method}, dt = t_c/50, {int(records.step[-1])} steps (t = {records.time[-1]:.4g} s), "
        f"{wall:.0f} s wall on this machine. "
        "Strengths chosen so that x(0) = E_b/(m T_g(0)) equals the thesis's for its c_b at m T_g(0) = 1e-10 J (the thesis's c_b = 0, 2e7, 2e8, 2e9 give 0, 0.0146, 0.146, 1.46).",
        "", "Final kinetic energy over each prediction of the energy ODE (eq 4.18):", "",
        "| x(0) | x(end) | collisions | / Haff | / exp(-x) | / eq 4.25+4.26 (thesis fit) | / Debye-Hueckel |"
        + (" / eq 4.25, our fit |" if OUR_FIT in names else ""),
        "|---|---|---|---|---|---|---|" + ("---|" if OUR_FIT in names else ""), *rows, "",
        *([f"Our fit: delta = {recorded_fit(p.volume_fraction, 'delta', 'epsilon')[0]:.3f}, epsilon = "
           f"{recorded_fit(p.volume_fraction, 'delta', 'epsilon')[1]:.4f} at nu = {p.volume_fraction}, from the "
           "elastic sweeps of experiments/barrier_sweep.py (its recorded results); the improved prediction of "
           "Fig 4.14 with parameters this code fitted itself.", ""] if OUR_FIT in names else []),
        f"Arrhenius slope (Fig 4.11, eq 4.21; windows with x <= 10, weights from sigma(ln I) = sqrt(2/C)): "
        f"alpha = {alpha:.3f} +- {alpha_error:.3f}. Thesis at nu = 0.076: alpha = {thesis['alpha_1']} (Fit 1, "
        f"Arrhenius), {thesis['alpha_3']} (Fit 3), Table 4.1 fit B {float(theory.arrhenius_alpha(0.076, 'B')):.3f}, "
        f"fit A {float(theory.arrhenius_alpha(0.076, 'A')):.3f}. Over the same windows (x up to "
        f"{numbers['x_max_fitted']:.3g}) and weights, the thesis's eq 4.25 with eq 4.26 has the slope "
        f"{alpha_thesis_here:.3f}: alpha falls with the range of x fitted, so this is the like-for-like number.", "",
        "Reading: a ratio below 1 means the gas lost more energy than that prediction; the two-particle barrier "
        "exp(-x) overestimates the repulsion because many-body screening lowers the effective barrier (eq 4.19)."
        + (" The quick mode is hot (f0 t_c = 0.03); its alpha has the statistical error quoted and a finite-size "
           "bias we have not measured." if mode == "quick" else ""),
    ]
    write_summary(out / "repulsive_cooling.md", lines)
    return numbers


def write_h5(path, scene, records, x0, strength, measured, predictions):
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        f.attrs["scene"] = json.dumps(scene.to_dict())
        f["time"] = records.time
        for name in ("kinetic_energy", "temperature", "collisions", "potential_energy"):
            f[f"records/{name}"] = records[name]
        f["x0"], f["strength"] = x0, strength
        for member, m in enumerate(measured):
            for key, value in m.items():
                f[f"windows/member{member}/{key}"] = value
        for (member, name), value in predictions.items():
            f[f"predictions/member{member}/{name.replace('/', '+')}"] = value
    tmp.replace(path)


def plot(path, scene, records, x0, measured, predictions):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = scene.particles
    fig, axes = plt.subplots(1, 4, figsize=(20, 4.5))
    t = records.time
    for member, m in enumerate(measured):
        color = f"C{member}"
        axes[0].loglog(t[1:], records["kinetic_energy"][member, 1:] / p.number, "o", ms=2, color=color,
                       label=f"x(0) = {x0[member]:.3g}")
        for name, style in (("two-particle exp(-x)", "--"), ("Debye-Hueckel screened", "-"),
                            ("thesis eq 4.25/4.26", ":"), (OUR_FIT, "-.")):
            if (member, name) in predictions:
                axes[0].loglog(t[1:], predictions[(member, name)][1:] / p.number, style, color=color, lw=1)
        axes[1].loglog(p.mass * m["mean_temperature"], m["frequency_ratio"] * np.asarray(theory.enskog_frequency(
            p.number / p.box_side**3, p.radius, m["mean_temperature"], p.volume_fraction)), "o", color=color)
        if x0[member] > 0:
            axes[2].plot(m["x"], np.log(np.clip(m["dissipation_ratio"], 1e-12, None)), "o", color=color)
            axes[3].loglog(1.0 / m["x"], dimensionless(m, scene.contact.restitution), "o", color=color,
                           label=f"x(0) = {x0[member]:.3g}")
    xx = np.linspace(0, 10, 50)
    axes[2].plot(xx, -xx, "k--", label="exp(-x)")
    axes[2].plot(xx, np.log(np.asarray(theory.screened_correction(xx, p.volume_fraction))), "k-", label="Debye-Hueckel")
    axes[2].plot(xx, -float(theory.arrhenius_alpha(p.volume_fraction, "B")) * xx, "k:", label="thesis alpha (fit B)")
    axes[0].set(xlabel="t [s]", ylabel="E_kin/N [J]", title="energy (dashed exp(-x), solid DH, dotted eq 4.25, dash-dot our fit)")
    axes[1].set(xlabel="m T_g [J]", ylabel="f_E [1/s]", title="collision frequency (Fig 4.7)")
    axes[2].set(xlabel="x = E_b/(m T_g)", ylabel="ln(I/I0)", title="Arrhenius plot (Fig 4.11)", xlim=(0, 10), ylim=(-10, 0.5))
    dimensionless_lines(axes[3], scene.contact.restitution)
    axes[0].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    axes[3].legend(fontsize=7)
    save_figure(fig, path)


def dimensionless(windows, restitution):
    """I* of Fig 4.9 (sec 4.3.3) per window: I/I0 times Haff's I*0(m T_g/E_b), the rate made
    independent of N and nu in units of the barrier (I0 is Haff's rate with g0(2a) of eq 4.8)."""
    return windows["dissipation_ratio"] * np.asarray(theory.haff_dimensionless_dissipation(1.0 / windows["x"], restitution))


def dimensionless_lines(ax, restitution):
    """Haff's I*0 and the two-particle I*0 exp(-E_b/(m T_g)) against m T_g/E_b (Fig 4.9)."""
    scaled = np.logspace(-1, 2, 100)
    haff = np.asarray(theory.haff_dimensionless_dissipation(scaled, restitution))
    ax.loglog(scaled, haff, "k-", label="Haff I*0")
    ax.loglog(scaled, haff * np.exp(-1.0 / scaled), "k--", label="two-particle")
    ax.set(xlabel="m T_g / E_b", ylabel="I*", title="dimensionless dissipation rate (Fig 4.9)",
           ylim=(1e-3, None))


def plot_sizes(path, directories):
    """Fig 4.9 left: I* against m T_g/E_b from runs of different N (their HDF5 files), one symbol per N."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for marker, directory in zip("os^D", directories):
        with h5py.File(pathlib.Path(directory) / "repulsive_cooling.h5", "r") as f:
            scene = granjax.Scene.from_dict(json.loads(f.attrs["scene"]))
            for member, x0 in enumerate(f["x0"][()]):
                if x0 > 0:
                    w = {k: v[()] for k, v in f[f"windows/member{member}"].items()}
                    ax.loglog(1.0 / w["x"], dimensionless(w, scene.contact.restitution), marker, mfc="none",
                              label=f"N = {scene.particles.number}, x(0) = {x0:.3g}")
    dimensionless_lines(ax, scene.contact.restitution)
    ax.legend(fontsize=7)
    save_figure(fig, path)


def main(argv=None):
    import argparse

    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--thesis-size", action="store_true")
    parser.add_argument("--numbers", type=int, nargs="+", default=[1000, 5832])
    parser.add_argument("--haff-times", type=float, nargs="+", default=[10.0, 30.0, 100.0])
    parser.add_argument("--out", default="experiments/results/repulsive_cooling_thesis")
    known, rest = parser.parse_known_args(argv)
    if not known.thesis_size:
        return main_for(__doc__, "repulsive_cooling", run, argv)
    numbers = run_thesis_size(known.out, numbers=known.numbers, haff_times=known.haff_times)
    print(json.dumps(numbers, indent=2, default=float))


if __name__ == "__main__":
    configure_cpu()
    main()
