"""Flat HLC against the direct sum in a self-gravitating ring over orbits: thesis Fig 5.5 (left).

The thesis ring (N = 4728, r = 0.9, the thesis's contacts t_c = 8 s, dt = 0.08 s) with
self-gravity c_e = -1e5 and -5e5, each with the direct sum and with flat HLC (H = 4) of
monopoles (m) and of monopoles and quadrupoles (m+q), all from the same initial state and all
kicked every K = 24 steps (the outer step of :mod:`experiments.ring_gravity`), so that the runs
differ only by the long-range method. Per run: the thermal energy over the escape energy,
m T_g(t)/E_e (T_g of eq 5.2 over all grains, E_e = |k| m^2/(2a)), at evenly spaced snapshots;
per HLC run its relative deviation from the direct sum and where the two part: the first
snapshot where the deviation exceeds ``PART`` (1 %). The thesis: at c_e = -1e5 the methods agree
over the whole range it shows, at -5e5 they diverge, and quadrupoles bring HLC closer.

Each run is its own checkpointed H5MD file (``OUT/runs/``, wall times in ``OUT/walls.json``),
deepened stage by stage (``--orbits 1 2.9`` runs every method to 1 T_Kep, reports, then
continues to 2.9): a killed driver continues where it stopped, and two drivers on one ``OUT``
share the runs.

    python -m experiments.ring_methods [--quick] [--orbits 1 2.9] [--out experiments/out/ring_methods]

Quick: N = 600, 0.01 T_Kep (the pipeline, not the physics).
"""

import pathlib

import h5py
import numpy as np

from experiments.common import (
    main_for, run_members, save_figure, stage_wall, stamp_machine, write_results, write_summary
)
from experiments.ring_gravity import KICK_EVERY, RECORD_EVERY
from granjax import rings
from granjax.io.h5md import read_records, read_snapshots
from granjax.runtime.host import configure_cpu

STRENGTHS = (-1e5, -5e5)
METHODS = {"direct": {"long_range": "direct"}, "hlc m": {"long_range": "hlc", "order": "m"},
           "hlc m+q": {"long_range": "hlc", "order": "m+q"}}
PART = 0.01
SNAPSHOTS_PER_ORBIT = 20


def scene_for(self_gravity, method, quick):
    return rings.thesis_ring(number=600 if quick else 4728, self_gravity=self_gravity, long_range_every=KICK_EVERY,
                             **METHODS[method])


def thermal_over_escape(scene, snapshots):
    """(t / T_Kep [S], m T_g / E_e [S]) of a run's snapshots (eq 5.2 over all grains)."""
    escape = abs(scene.strength) * scene.particle_mass**2 / (2.0 * scene.particle_radius)
    orbits = np.array([t for t, _, _ in snapshots]) / scene.kepler_period
    return orbits, np.array([scene.particle_mass * rings.ring_temperature(v[0]) for _, _, v in snapshots]) / escape


def parting(orbits, deviation, threshold=PART):
    """The first time [T_Kep] where |deviation| exceeds ``threshold`` (None if it never does)."""
    beyond = np.flatnonzero(np.abs(deviation) > threshold)
    return float(orbits[beyond[0]]) if beyond.size else None


def run(out, quick=False, stages=(1.0, 2.9)):
    out = pathlib.Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    stages = (0.01,) if quick else tuple(stages)
    for orbits in stages:
        scenes = {(c, m): scene_for(c, m, quick) for c in STRENGTHS for m in METHODS}
        members = []
        for (c, method), scene in scenes.items():
            key = f"c{c:g}_{method.replace(' ', '_')}"
            snapshots = max(1, round(SNAPSHOTS_PER_ORBIT * orbits))
            members.append((key, out / "runs" / f"{key}.h5", scene.to_scene(
                duration=orbits * scene.kepler_period, record_every=RECORD_EVERY, snapshots=snapshots),
                f"c_e = {c:g}, {method}, {orbits:g} T_Kep"))
        walls = run_members(out / "walls.json", members)
        numbers = {"quick": quick, "orbits": orbits, "number": next(iter(scenes.values())).number,
                   "kick_every": KICK_EVERY, "part_threshold": PART, "strengths": {}}
        curves = {}
        for ((c, method), scene), (key, path, run_scene, _) in zip(scenes.items(), members):
            snapshots = [s for s in read_snapshots(path) if s[0] <= run_scene.integration.duration * (1 + 1e-9)]
            curves[(c, method)] = thermal_over_escape(scene, snapshots)
            entry = numbers["strengths"].setdefault(f"{c:g}", {"initial_thermal_over_escape": None, "methods": {}})
            entry["initial_thermal_over_escape"] = float(curves[(c, method)][1][0])
            records = read_records(path, scene.number)
            entry["methods"][method] = {"wall_seconds": stage_wall(walls, [key], run_scene.integration.duration),
                                        "final_thermal_over_escape": float(curves[(c, method)][1][-1]),
                                        "collisions": int(np.interp(run_scene.integration.duration, records.time,
                                                                    records["collisions"][0]))}
        for c in STRENGTHS:
            reference = curves[(c, "direct")][1]
            for method in METHODS:
                if method == "direct":
                    continue
                orbits_axis, values = curves[(c, method)]
                deviation = values / reference - 1.0
                numbers["strengths"][f"{c:g}"]["methods"][method].update(
                    largest_deviation=float(np.max(np.abs(deviation))), final_deviation=float(deviation[-1]),
                    parts_at_orbits=parting(orbits_axis, deviation))
        write(out, numbers, curves)
    return numbers


def write(out, numbers, curves):
    tmp = out / "ring_methods.h5.tmp"
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        for (c, method), (orbits, values) in curves.items():
            f[f"c{c:g}/{method}/orbits"] = orbits
            f[f"c{c:g}/{method}/thermal_over_escape"] = values
    tmp.replace(out / "ring_methods.h5")
    write_results(out / "ring_methods.json", numbers)
    write_summary(out / "ring_methods.md", summary(numbers))
    plot(out / "ring_methods.png", curves)


def summary(numbers):
    lines = ["# HLC against the direct sum in a self-gravitating ring (thesis Fig 5.5 left)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; thesis ring N = {numbers['number']}, r = 0.9, the "
             f"thesis's contacts, {numbers['orbits']:g} T_Kep, self-gravity kicked every {numbers['kick_every']} steps "
             "by every method.", "",
             "| c_e | m T_g(0)/E_e | method | m T_g(end)/E_e | largest abs deviation from direct | deviation at end | "
             f"parts (deviation > {100 * numbers['part_threshold']:g} %) at T_Kep | collisions | wall s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c, entry in numbers["strengths"].items():
        for method, d in entry["methods"].items():
            parts = d.get("parts_at_orbits")
            lines.append(f"| {c} | {entry['initial_thermal_over_escape']:.3g} | {method} | "
                         f"{d['final_thermal_over_escape']:.4g} | "
                         + (f"{d['largest_deviation']:.2e} | {d['final_deviation']:+.2e} | "
                            f"{'never' if parts is None else f'{parts:.2f}'}" if method != "direct" else "- | - | -")
                         + f" | {d['collisions']} | {d['wall_seconds']:.0f} |")
    lines += ["", "Beside the thesis: at c_e = -1e5 HLC and the direct sum agree over the whole range shown; at -5e5 "
              "they diverge (it expects agreement for m T_g(0)/E_e > 1); quadrupoles bring HLC closer. Both runs of "
              "a pair start from the same state and differ only in the long-range forces, so a deviation here is "
              "HLC's force error carried by the ring's dynamics (chaotic: any difference grows), not statistics."]
    return "\n".join(lines) + "\n"


def plot(path, curves):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    styles = {"direct": "k-", "hlc m": "o:", "hlc m+q": "s--"}
    for (c, method), (orbits, values) in curves.items():
        axes[0].plot(orbits, values, styles[method], ms=3, label=f"c_e = {c:g}, {method}")
        if method != "direct":
            axes[1].plot(orbits, values / curves[(c, "direct")][1] - 1.0, styles[method], ms=3,
                         label=f"c_e = {c:g}, {method}")
    axes[0].set(xlabel="t / T_Kep", ylabel="m T_g / E_e", yscale="log", title="Fig 5.5 left")
    axes[1].set(xlabel="t / T_Kep", ylabel="HLC / direct - 1", title="where the methods part")
    axes[1].axhline(PART, color="grey", lw=0.5)
    axes[1].axhline(-PART, color="grey", lw=0.5)
    for ax in axes:
        ax.legend(fontsize=7)
    save_figure(fig, path)


def main(argv=None):
    main_for(__doc__, "ring_methods", run, argv,
        lambda parser: parser.add_argument("--orbits", dest="stages", type=float, nargs="+", default=[1.0, 2.9],
                                           help="stages [T_Kep]"))


if __name__ == "__main__":
    configure_cpu()
    main()
