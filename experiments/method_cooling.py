"""Long-range methods in a cooling gas: thesis Figs 3.11 (repulsive) and 3.12 (attractive).

The same cooling run (r = 0.85, periodic box, elastic equilibration first) with each long-range
method in turn: the thesis's N^2 reference (minimum image with the shifted force of eq 3.18 at
r_oco = L/2, as in Fig 3.10), HLC with monopoles ("m") and with quadrupoles ("m+q"), and the
true neutralised periodic sum (P3M at tolerance 1e-3, tests/test_p3m_periodic.py). One
vmapped ensemble per method and density, one member per strength: c_b = 2e7 and 2e8
(repulsive) and c_e = -2e7 (attractive), with x(0) = E/(m T_g(0)) as in the thesis at m T_g(0) =
1e-10 J (the scaling of experiments/repulsive_cooling.py). Measured: m T_g(t)/|E| per member and
method, and where each method parts from the N^2 run (T_g ratio beyond three standard errors of
the temperature of N particles, sqrt(2/(3N)) relative, for two consecutive records).

    python -m experiments.method_cooling [--quick] [--out experiments/out/method_cooling]
    python -m experiments.method_cooling --thesis-size [--haff-times 1 3 8] [--densities 0.152]
    python -m experiments.method_cooling --thesis-size --transition-seeds 12 13 14

Every method is kicked every 25 steps. Quick mode: N = 216, HLC H = 1 with the 27-cell near
field, 0.2 Haff times; this shows the pipeline, not the thesis's parting, which sets in once
m T_g < E_b (x > 1), reached only at c_b = 2e8 after several Haff times (``--densities`` runs a
subset; CI runs nu = 0.152). Full mode: N = 4913, H = 2 and the inner cut-off sphere (the
thesis's choices), 8 Haff times in one sitting; the thesis-size mode does the same and more in
checkpointed stages.

Thesis-size mode (:func:`run_thesis_size`): N = 4913 (Fig 3.10's), every method kicked every 25
steps (K dt = t_c/2, the same splitting for all, so their differences are their force errors):
the N^2 reference, HLC m and m+q at H = 2 and 3 (inner cut-off sphere), and the periodic P3M at
tolerance 1e-3 as the true periodic sum the thesis did not have. Each (density, method,
strength) is its own checkpointed ``granjax.run`` (``experiments.common.run_members``),
deepened in stages (``--haff-times``, shortest in simulated time first); the comparison is
rewritten as each stage completes, per density at the deepest stage reached, and a killed driver
continues where it stopped. N^2 against P3M is the minimum-image error; HLC
against N^2 HLC's own error as the thesis measured it; HLC against P3M both together.
"""

import json
import pathlib
import time

import h5py
import numpy as np

from experiments.common import (
    densities_option, main_for, members_done, read_walls, run_members, save_figure, stack_members, stage_wall,
    stamp_machine, write_results, write_summary,
)
from experiments.repulsive_cooling import setup, simulate_cooling, stage_duration
from granjax import theory
from granjax.io.h5md import read_records
from granjax.registry import MethodRefused
from granjax.runtime.host import configure_cpu, machine

THESIS_STRENGTHS = (2e7, 2e8, -2e7)  # c_b, c_b, c_e of Figs 3.11 and 3.12
DENSITIES = (0.010, 0.152)


def compared_methods(levels=(2, 3), near_field="sphere"):
    """The comparison's methods, each kicked every 25 steps (K dt = t_c/2, the same splitting for
    all, so their differences are their force errors)."""
    every = {"every": 25}
    hlc = {f"HLC {order} H={h}": {"method": "hlc", "levels": h, "order": order, "near_field": near_field, **every}
           for h in levels for order in ("m", "m+q")}
    return {"N^2 shifted": {"method": "direct", "images": "shifted", **every}, **hlc,
            "P3M 1e-3": {"method": "p3m", "tolerance": 1e-3, **every}}


def thesis_size_stage(out, volume_fraction, haff_times, *, number, strengths, levels, seed=None):
    """One stage of the thesis-size comparison at one density: its member runs (``(key, path,
    scene, label)``, see ``experiments.common.run_members``) per method, the methods the scene
    refuses, and what the report needs (duration [s], x(0), the reference energies E [J]).
    ``seed``: another initial state than the comparison's (runs under ``out/seed{seed}``)."""
    scene, x0, strength = setup(False, volume_fraction=volume_fraction, strengths=strengths, number=number)
    prefix = ""
    if seed is not None:
        scene, prefix = scene.replace(particles={"seed": seed}), f"seed{seed}/"
    p = scene.particles
    f0, duration = stage_duration(scene, haff_times)
    stage = {"volume_fraction": volume_fraction, "haff_times": haff_times, "duration": duration, "x0": x0,
             "mass": p.mass, "energy": np.abs(np.asarray(theory.contact_energy(strength, p.mass, p.radius))),
             "methods": {}, "refused": []}
    for name, long_range in compared_methods(levels).items():
        try:  # a method the scene refuses here (HLC H = 3 in the dense box) is named, not run
            scenes = [scene.replace(long_range={**long_range, "strength": float(s)},
                                    integration={"equilibration": 3.0 / f0, "duration": duration})
                      for s in strength]
        except MethodRefused as refused:
            stage["refused"].append({"volume_fraction": volume_fraction, "method": name, "reason": str(refused)})
            continue
        folder = out / f"{prefix}nu{volume_fraction}" / name.replace(" ", "_").replace("^", "").replace("=", "")
        stage["methods"][name] = [(f"{prefix}nu{volume_fraction}/{name}/c{k}", folder / f"c{k}.h5", run_scene,
                                   f"{prefix}{name}, c = {strengths[k]:g}") for k, run_scene in enumerate(scenes)]
    return stage


def run_thesis_size(out, *, number=4913, haff_times=(1.0, 3.0, 8.0), densities=DENSITIES, strengths=THESIS_STRENGTHS,
                    levels=(2, 3)):
    """Figs 3.11 and 3.12 at the thesis's N, deepened stage by stage (see the module docstring):
    ``out/nu{nu}/{method}/c{k}.h5`` per run and ``out/walls.json`` their wall times. Stages run
    shortest first in simulated time (at nu = 0.152 a Haff time is 0.71 s, at 0.010 15.9 s), so
    the dense gas reaches m T_g < E_b first. After each stage method_cooling.{h5,png,md,json} in
    ``out`` report, per density, the deepest stage all its runs have reached (``haff_times``
    by density), from this sitting or an earlier one."""
    out = pathlib.Path(out)
    walls_path = out / "walls.json"
    stages = sorted((thesis_size_stage(out, nu, h, number=number, strengths=strengths, levels=levels)
                     for nu in DENSITIES for h in haff_times), key=lambda stage: stage["duration"])
    walls = read_walls(walls_path)
    deepest = {}  # density -> its deepest stage every run has reached
    for stage in stages:
        if members_done(walls, [m for runs in stage["methods"].values() for m in runs]):
            deepest[stage["volume_fraction"]] = stage
    numbers = None
    for stage in stages:
        nu = stage["volume_fraction"]
        if nu not in densities or (nu in deepest and deepest[nu]["duration"] >= stage["duration"]):
            continue
        for runs in stage["methods"].values():
            runs[0][1].parent.mkdir(parents=True, exist_ok=True)
        walls = run_members(walls_path, [m for runs in stage["methods"].values() for m in runs])
        deepest[nu] = stage
        numbers = report_thesis_size(out, deepest, walls, number=number, strengths=strengths, levels=levels)
    return numbers or report_thesis_size(out, deepest, walls, number=number, strengths=strengths, levels=levels)


def report_thesis_size(out, deepest, walls, *, number, strengths, levels):
    """Write method_cooling.{h5,png,md,json} in ``out`` from each density's deepest stage
    (``deepest``: density -> :func:`thesis_size_stage`); returns the summary's numbers."""
    curves = {}
    numbers = {"machine": machine(), "quick": False, "mode": "thesis size", "number": number,
               "levels": " and ".join(map(str, levels)), "near_field": "sphere", "every": 25,
               "haff_times": {str(nu): stage["haff_times"] for nu, stage in sorted(deepest.items())},
               "strengths": list(strengths), "runs": [], "refused": []}
    for nu, stage in sorted(deepest.items()):
        for name, runs in stage["methods"].items():
            records = stack_members([read_records(m[1], number) for m in runs], until=stage["duration"])
            curves[(nu, name)] = (records.time, stage["mass"] * records["temperature"] / stage["energy"][:, None])
            numbers["runs"].append({"volume_fraction": nu, "method": name, "steps": int(records.step[-1]),
                                    "seconds": stage_wall(walls, [m[0] for m in runs], stage["duration"])})
        numbers["refused"] += stage["refused"]
        numbers[f"x0 nu={nu}"] = [float(x) for x in stage["x0"]]
    numbers["wall_seconds"] = sum(r["seconds"] for r in numbers["runs"])
    numbers["comparison"] = compare(curves, number, "N^2 shifted", strengths)
    numbers["comparison_to_periodic"] = compare(curves, number, "P3M 1e-3", strengths)
    write_h5(out / "method_cooling.h5", curves, numbers)
    plot(out / "method_cooling.png", curves, strengths)
    summarise(out / "method_cooling.md", numbers)
    write_results(out / "method_cooling.json", numbers)
    return numbers


def transition_replicas(out, *, seeds=(12, 13, 14), volume_fraction=0.152, haff_times=5.0, number=4913,
                        attraction=-2e7):
    """The spread of Fig 3.12's transition time: the attractive member (c_e = ``attraction``) from
    further initial states (``seeds``; the comparison's own runs start from seed 11, whose
    transitions join them where its stage reaches ``haff_times``), with N^2, HLC m and m+q at H = 2
    and P3M, each to ``haff_times`` Haff times. Writes transitions.{json,md} in ``out``: per
    method the transition times (:func:`transition`), their mean and standard error, and the mean
    of each method's time over the N^2 run's from the same initial state; returns those numbers."""
    out = pathlib.Path(out)
    walls_path = out / "walls.json"
    stages = {seed: thesis_size_stage(out, volume_fraction, haff_times, number=number, strengths=(attraction,),
                                      levels=(2,), seed=seed) for seed in seeds}
    for stage in stages.values():
        for runs in stage["methods"].values():
            runs[0][1].parent.mkdir(parents=True, exist_ok=True)
        walls = run_members(walls_path, [m for runs in stage["methods"].values() for m in runs])
    times = {}  # method -> {seed: transition time or None}
    for seed, stage in stages.items():
        for name, runs in stage["methods"].items():
            records = stack_members([read_records(runs[0][1], number)], until=stage["duration"])
            times.setdefault(name, {})[seed] = transition(records.time, records["temperature"][0], number)
    main = thesis_size_stage(out, volume_fraction, haff_times, number=number, strengths=THESIS_STRENGTHS,
                             levels=(2,))
    member = THESIS_STRENGTHS.index(attraction)
    if members_done(read_walls(walls_path), [m for runs in main["methods"].values() for m in runs]):
        for name, runs in main["methods"].items():
            records = stack_members([read_records(runs[member][1], number)], until=main["duration"])
            times[name][11] = transition(records.time, records["temperature"][0], number)
    numbers = {"machine": machine(), "volume_fraction": volume_fraction, "c": attraction, "number": number,
               "haff_times": haff_times, "duration_s": stages[seeds[0]]["duration"], "methods": {},
               "wall_seconds": sum(stage_wall(walls, [m[0] for runs in stage["methods"].values() for m in runs],
                                              stage["duration"]) for stage in stages.values())}
    reference = times["N^2 shifted"]
    for name, by_seed in times.items():
        came = [t for t in by_seed.values() if t is not None]
        paired = [by_seed[k] / reference[k] for k in by_seed if by_seed[k] is not None and reference.get(k)]
        numbers["methods"][name] = {
            "transition_at_time": {str(k): t for k, t in sorted(by_seed.items())},
            "mean": float(np.mean(came)) if came else None,
            "standard_error": float(np.std(came, ddof=1) / np.sqrt(len(came))) if len(came) > 1 else None,
            "over_N2_mean": float(np.mean(paired)) if paired else None,
            "over_N2_standard_error": float(np.std(paired, ddof=1) / np.sqrt(len(paired))) if len(paired) > 1 else None,
        }
    write_results(out / "transitions.json", numbers)
    summarise_transitions(out / "transitions.md", numbers)
    return numbers


def summarise_transitions(path, numbers):
    def value(x, error=None, unit=""):
        return "-" if x is None else f"{x:.3g}{unit}" + ("" if error is None else f" +- {error:.2g}{unit}")

    rows = "\n".join(f"| {name} | " + ", ".join("not yet" if t is None else f"{t:.3g}"
                                               for t in m["transition_at_time"].values())
                     + f" | {value(m['mean'], m['standard_error'], ' s')} | "
                       f"{value(m['over_N2_mean'], m['over_N2_standard_error'])} |"
                     for name, m in numbers["methods"].items())
    seeds = list(next(iter(numbers["methods"].values()))["transition_at_time"])
    seeds = ", ".join(seeds) + (" (11: the comparison's own runs)" if "11" in seeds else "")
    write_summary(path, f"""# When the attractive gas leaves the homogeneous regime, per method (Fig 3.12)

nu = {numbers['volume_fraction']}, c_e = {numbers['c']:g}, N = {numbers['number']}, r = 0.85, every method
kicked every 25 steps; {numbers['haff_times']:g} Haff times ({numbers['duration_s']:.3g} s) from the initial
states of seeds {seeds}; {numbers['wall_seconds']:.0f} s wall.
The transition is where T_g had its lowest value before it first rose above it by more than
three standard errors (the thesis's "sudden increase of the kinetic energy").

| method | transition time [s] per seed | mean | over N^2's from the same start |
|---|---|---|---|
{rows}

Thesis: HLC's transition comes earlier than N^2's (a stronger effective attraction), m+q slightly
later than m. Errors are standard errors over the initial states.
""")


def parting(reference, other, number):
    """First record index where other/reference - 1 exceeds 3 sqrt(2/(3N)) twice in a row, or None."""
    bound = 3.0 * np.sqrt(2.0 / (3.0 * number))
    off = np.abs(other / reference - 1.0) > bound
    both = np.flatnonzero(off[:-1] & off[1:])
    return int(both[0]) if both.size else None


def run(out, quick=False, densities=DENSITIES):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # quick: the 27-cell near field, 5x cheaper than the inner cut-off sphere at N = 216 and H = 1
    number, levels, near_field, haff_times = (216, 1, "cells", 0.2) if quick else (4913, 2, "sphere", 8.0)
    curves, numbers = {}, {"quick": quick, "number": number, "levels": levels, "near_field": near_field,
                           "haff_times": haff_times, "every": 25, "runs": []}
    start = time.perf_counter()
    for nu in densities or DENSITIES:
        scene, x0, strength = setup(quick, volume_fraction=nu, strengths=THESIS_STRENGTHS)
        scene = scene.replace(particles={"number": number})
        p = scene.particles
        energy = np.abs(np.asarray(theory.contact_energy(strength, p.mass, p.radius)))
        for name, long_range in compared_methods((levels,), near_field).items():
            began = time.perf_counter()
            records, _, tau = simulate_cooling(scene.replace(long_range=long_range), strength, haff_times)
            curves[(nu, name)] = (records.time, p.mass * records["temperature"] / energy[:, None])
            numbers["runs"].append({"volume_fraction": nu, "method": name, "seconds": time.perf_counter() - began,
                                    "steps": int(records.step[-1]), "haff_time": tau})
            print(json.dumps(numbers["runs"][-1]), flush=True)
        numbers[f"x0 nu={nu}"] = [float(x) for x in x0]
    numbers["wall_seconds"] = time.perf_counter() - start
    numbers["comparison"] = compare(curves, number)
    numbers["comparison_to_periodic"] = compare(curves, number, "P3M 1e-3")
    write_h5(out / "method_cooling.h5", curves, numbers)
    plot(out / "method_cooling.png", curves)
    summarise(out / "method_cooling.md", numbers)
    write_results(out / "method_cooling.json", numbers)
    return numbers


def transition(time_axis, curve, number):
    """Time [s] of an attractive gas's transition from the homogeneous to the inhomogeneous regime
    (ch. 3 footnote 5: a sudden rise of the kinetic energy): where T_g (``curve``, any units) had
    its lowest value before it first rose above that value by more than three standard errors of
    the temperature of ``number`` particles; None while it has not. The first rise, since a
    clustered gas cools on and may fall below that minimum later."""
    lowest = np.minimum.accumulate(curve)
    risen = np.flatnonzero(curve / lowest - 1.0 > 3.0 * np.sqrt(2.0 / (3.0 * number)))
    return None if risen.size == 0 else float(time_axis[int(np.argmin(curve[:risen[0] + 1]))])


def compare(curves, number, reference="N^2 shifted", strengths=THESIS_STRENGTHS):
    """Per density, member and method: final T_g over the ``reference`` run's, where it parts from
    it, and for attraction (c < 0) both runs' transition times (:func:`transition`)."""
    rows = []
    densities = sorted({nu for nu, _ in curves})
    for nu in densities:
        time_axis, baseline = curves[(nu, reference)]
        for name in [n for d, n in curves if d == nu and n != reference]:
            _, other = curves[(nu, name)]
            length = min(other.shape[1], baseline.shape[1])
            other, base = other[:, :length], baseline[:, :length]
            for member, c in enumerate(strengths):
                index = parting(base[member], other[member], number)
                rows.append({"volume_fraction": nu, "c": c, "method": name, "reference": reference,
                             "final_ratio": float(other[member, -1] / base[member, -1]),
                             "final_mT_over_E_reference": float(base[member, -1]),
                             "parts_at_time": None if index is None else float(time_axis[index]),
                             "parts_at_mT_over_E": None if index is None else float(base[member, index])})
                if c < 0:
                    rows[-1]["transition_at_time"] = transition(time_axis[:length], other[member], number)
                    rows[-1]["reference_transition_at_time"] = transition(time_axis[:length], base[member], number)
    return rows


def write_h5(path, curves, numbers):
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        f.attrs["numbers"] = json.dumps(numbers, default=float)
        for (nu, name), (t, ratio) in curves.items():
            group = f.create_group(f"nu={nu}/{name.replace('^', '')}")
            group["time"], group["mT_over_E"] = t, ratio
            group.attrs["members_c"] = numbers.get("strengths", THESIS_STRENGTHS)
    tmp.replace(path)


def plot(path, curves, strengths=THESIS_STRENGTHS):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    densities = sorted({nu for nu, _ in curves})
    names = list(dict.fromkeys(name for _, name in curves))
    fig, axes = plt.subplots(len(densities), len(strengths), figsize=(5 * len(strengths), 4 * len(densities)),
                             squeeze=False)
    styles = {"N^2 shifted": "k-", "P3M 1e-3": "r--", "HLC m H=1": "s", "HLC m+q H=1": "o", "HLC m H=2": "s",
              "HLC m+q H=2": "o", "HLC m H=3": "v", "HLC m+q H=3": "^"}
    for row, nu in enumerate(densities):
        for member, c in enumerate(strengths):
            ax = axes[row, member]
            for name in (n for n in names if (nu, n) in curves):
                t, ratio = curves[(nu, name)]
                ax.loglog(t[1:], ratio[member, 1:], styles.get(name, "x"), ms=3, mfc="none", label=name)
            ax.axhline(1.0, color="grey", lw=0.5)
            kind = "c_b" if c > 0 else "c_e"
            ax.set(xlabel="t [s]", ylabel="m T_g / |E|", title=f"nu = {nu}, {kind} = {c:g}")
            ax.legend(fontsize=7)
    save_figure(fig, path)


QUICK_NOTE = ("The quick mode stays at m T_g > E for c = 2e7 and c_b = 2e8 alike (x(0) = 0.015 and 0.15, growing "
              "~1.4x in 0.2 Haff times), so it cannot show that parting; its ratios measure how far the methods "
              "differ in the hot regime. P3M is the true periodic sum; N^2 with the shifted cut-off and HLC both "
              "leave out or alter the images beyond r_oco. With H = 1 and the 27-cell near field a periodic HLC "
              "has no far field left, so 'HLC m H=1' and 'HLC m+q H=1' are the same sum there and agree to the "
              "last digit.")


def summarise(path, numbers):
    runs = "\n".join(f"| {r['volume_fraction']} | {r['method']} | {r['steps']} | {r['seconds']:.0f} |"
                     for r in numbers["runs"])
    def table(comparison):
        return "\n".join(
            f"| {r['volume_fraction']} | {r['c']:g} | {r['method']} | {r['final_ratio']:.3f} | "
            f"{r['final_mT_over_E_reference']:.3g} | "
            + ("-" if r["parts_at_time"] is None else
               f"t = {r['parts_at_time']:.3g} s, m T_g/|E| = {r['parts_at_mT_over_E']:.3g}")
            + " |" for r in comparison)

    rows = table(numbers["comparison"])
    transitions = {}
    for r in numbers["comparison"] + numbers.get("comparison_to_periodic", []):
        if "transition_at_time" in r:
            at = transitions.setdefault((r["volume_fraction"], r["c"]), {})
            at[r["method"]], at[r["reference"]] = r["transition_at_time"], r["reference_transition_at_time"]
    transitions = "".join(
        f"\nTransition to the inhomogeneous regime (the lowest T_g before its first rise), nu = {nu}, c = {c:g}: "
        + ", ".join(f"{name} " + ("not yet" if t is None else f"t = {t:.3g} s") for name, t in at.items()) + ".\n"
        for (nu, c), at in transitions.items())
    refused = "".join(f"\nNot run at nu = {r['volume_fraction']}: {r['method']} ({r['reason']})."
                      for r in numbers.get("refused", []))
    periodic = ""
    if "comparison_to_periodic" in numbers:
        periodic = ("\nThe same against the true periodic sum (P3M at tolerance 1e-3): N^2's row is the "
                    "minimum-image error, each HLC row HLC's own error and the minimum image's together.\n\n"
                    "| nu | c | method | T_g / T_g(P3M) at end | m T_g/|E| (P3M) at end | parts |\n"
                    "|---|---|---|---|---|---|\n" + table(numbers["comparison_to_periodic"]) + "\n")
    mode = numbers.get("mode", "quick" if numbers["quick"] else "full")
    spans = numbers["haff_times"]
    spans = (f"{spans} Haff times" if not isinstance(spans, dict) else
             "Haff times reached: " + ", ".join(f"{h:g} at nu = {nu}" for nu, h in spans.items()))
    kicks = f", long range kicked every {numbers['every']} steps" if "every" in numbers else ""
    text = f"""# Long-range methods in a cooling gas (thesis Figs 3.11, 3.12)

Mode: {mode}; N = {numbers['number']}, HLC H = {numbers['levels']} (near field
"{numbers['near_field']}"), r = 0.85{kicks},
{spans}, {numbers['wall_seconds']:.0f} s wall on this machine.

| nu | method | steps | seconds |
|---|---|---|---|
{runs}
{refused}
T_g at the end over the N^2 run's, and where the method parts from it (beyond 3 standard errors
of T_g, two records in a row):

| nu | c | method | T_g / T_g(N^2) at end | m T_g/|E| (N^2) at end | parts |
|---|---|---|---|---|---|
{rows}
{transitions}{periodic}
Thesis: HLC follows N^2 while m T_g >~ E_b and then cools more slowly for repulsion (a weaker
effective potential) and clusters earlier for attraction (a stronger one); m+q is slightly
closer to N^2 than m. Ratios within ~sqrt(2/(3N)) = {np.sqrt(2 / (3 * numbers['number'])):.3f} are
agreement (different force errors decorrelate the trajectories). {QUICK_NOTE if numbers['quick'] else ''}
"""
    write_summary(path, text)


def main(argv=None):
    import argparse

    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--thesis-size", action="store_true")
    parser.add_argument("--haff-times", type=float, nargs="+", default=[1.0, 3.0, 8.0])
    parser.add_argument("--number", type=int, default=4913)
    parser.add_argument("--out", default="experiments/results/method_cooling_thesis")
    densities_option(DENSITIES)(parser)
    parser.add_argument("--transition-seeds", type=int, nargs="+")
    known, _ = parser.parse_known_args(argv)
    if not known.thesis_size:
        return main_for(__doc__, "method_cooling", run, argv, densities_option(DENSITIES))
    if known.transition_seeds:
        numbers = transition_replicas(known.out, seeds=tuple(known.transition_seeds), number=known.number)
        return print(json.dumps(numbers["methods"], indent=2))
    numbers = run_thesis_size(known.out, number=known.number, haff_times=known.haff_times,
                              densities=tuple(known.densities or DENSITIES))
    print(json.dumps({k: v for k, v in numbers.items() if k != "runs"}, indent=2, default=float))


if __name__ == "__main__":
    configure_cpu()
    main()
