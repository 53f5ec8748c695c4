"""Cost of a step against N: thesis Fig 3.9 (left) and the "235 / 166 / 26 days" of sec 3.8.

The thesis timed 100 steps of a homogeneous periodic gas with 1/r forces on one 3 GHz processor,
for the direct sum and its HLC at H = 2 and 3, and found O(N^2) and O(N log_3 N) until the cells
fill up (Fig 3.9); at N = 5832 a 9e6-step run took 235 days (direct), 166 (HLC H = 2) and 26
(H = 3). Here: the same gas (nu = 0.076, c_b = 2e8, r = 0.85, dt = t_c/50), the full step
(contacts and long range) of the direct sum, HLC m+q at H = 2 and 3 (the thesis's inner cut-off
sphere), the periodic P3M at tolerance 1e-3 (every step, and kicked every 25 steps as the ch. 4 runs use it)
and the contact step alone, each a jitted block of
steps timed after its warm-up call (median of ``repeats``), on the cores the process may use
(run it under ``taskset -c 1`` for the thesis's single processor). A size whose state does not
fit, or whose fixed H makes cells narrower than a particle, is recorded with the reason. Rows are
saved as they are taken (``cost_scaling_rows.json``, with the machine record); a rerun into the
same folder on the same host and cores times only the rows still missing (rows of another host are
timed again: one file, one host).

    taskset -c 1 python -m experiments.cost_scaling [--quick] [--out experiments/results/cost_scaling]

Quick mode: N = 216 and 1000, one repeat (the pipeline, not the figure).
"""

import json
import math
import os
import pathlib
import time

import h5py
import numpy as np

import granjax
from benchmarks.timing import machine, median_time, prepared_block
from experiments.common import main_for, save_figure, stamp_machine, write_results, write_summary
from granjax.runtime.host import configure_cpu

THESIS_DAYS = {"direct": 235.0, "hlc H=2": 166.0, "hlc H=3": 26.0}  # sec 3.8, N = 5832, 9e6 steps
THESIS_STEPS = 9e6
FULL_SIZES = (1000, 2000, 5832, 10000, 20000, 50000, 100000)
QUICK_SIZES = (216, 1000)
KICKS = 25


def variants(number):
    """The timed scenes at ``number`` particles: name -> scene (or the ValueError that refused it)."""
    base = granjax.demo_scene().replace(particles={"number": number}, contact={"restitution": 0.85},
                                        integration={"record_every": 1})
    long_range = {"thesis_c": 2e8}
    settings = {
        "contacts only": None,
        "direct": {"method": "direct"},
        "hlc H=2": {"method": "hlc", "levels": 2},
        "hlc H=3": {"method": "hlc", "levels": 3},
        "p3m tol=1e-3": {"method": "p3m", "tolerance": 1e-3},
        # what a user runs: the same P3M kicked every 25 steps (energy error 4.9e-6, multiple_time_step.json)
        "p3m tol=1e-3 every 25": {"method": "p3m", "tolerance": 1e-3, "every": KICKS},
    }
    scenes = {}
    for name, lr in settings.items():
        try:
            scene = base if lr is None else base.replace(integration={"record_every": lr.get("every", 1)},
                                                           long_range={**long_range, **lr})
            scenes[name] = scene
        except ValueError as refused:  # e.g. a fixed H whose cells are narrower than a particle
            scenes[name] = refused
    return scenes


def steps_for(name, number):
    """Steps per timed block: ~0.2-2 s a call on one core, at least one step (two long-range
    periods where the long range is kicked every ``KICKS`` steps)."""
    if name.endswith(f"every {KICKS}"):
        return 2 * KICKS
    pairs = number * number if name == "direct" else 200.0 * number
    return int(min(20, max(1, 2e8 / pairs)))


def time_scene(scene, name, number, repeats):
    """Seconds per step (median of ``repeats`` blocks after the warm-up) and the wall spent."""
    start = time.perf_counter()
    steps = steps_for(name, number)
    call, _, _ = prepared_block(scene, steps, spread=False)
    seconds, _ = median_time(call, repeats)
    return seconds / steps, steps, time.perf_counter() - start


def measure(sizes, repeats, partial):
    """{name: {N: row}} where a row holds seconds_per_step, seconds_per_100_steps and steps, or
    the reason the size was not timed. Each row is saved to the JSON file ``partial`` as it is
    taken, and rows already there from this host (:func:`machine`, cores included) are kept, so
    a run killed (say, by the kernel for memory) goes on where it stopped."""
    table = {}
    if partial.exists():
        saved = json.loads(partial.read_text())
        if saved.get("machine") == machine():
            table = {name: {int(n): r for n, r in rows.items()} for name, rows in saved["rows"].items()}
        else:
            print(f"{partial}: taken on another host or core count; timing every row again", flush=True)
    for number in sizes:
        for name, scene in variants(number).items():
            if number in table.get(name, {}):
                continue
            row = {"number": number}
            if isinstance(scene, ValueError):
                row["skipped"] = str(scene)
            else:
                try:
                    per_step, steps, wall = time_scene(scene, name, number, repeats)
                    row.update(seconds_per_step=per_step, seconds_per_100_steps=100 * per_step, steps_timed=steps,
                               wall_s=wall)
                    if name.startswith("hlc"):
                        cells = 3 ** (3 * scene.long_range.settings.levels)
                        row["particles_per_cell"] = number / cells
                except (MemoryError, ValueError, RuntimeError) as failed:  # XLA's out-of-memory is a RuntimeError
                    row["skipped"] = f"{type(failed).__name__}: {str(failed).splitlines()[0][:300]}"
            table.setdefault(name, {})[number] = row
            print(name, json.dumps(row), flush=True)
            write_results(partial, {"rows": {k: {str(n): r for n, r in v.items()} for k, v in table.items()}},
                          indent=1)
    return table


def scaling_exponent(rows, model):
    """Least-squares slope of ln(t) against ln(model(N)) over the timed rows (1 = as the model)."""
    timed = [(n, r["seconds_per_step"]) for n, r in rows.items() if "seconds_per_step" in r]
    if len(timed) < 2:
        return None
    n, t = np.array(timed, float).T
    return float(np.polyfit(np.log(model(n)), np.log(t), 1)[0])


def n_log3_n(n):
    return n * np.log(n) / math.log(3.0)


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sizes = QUICK_SIZES if quick else FULL_SIZES
    start = time.perf_counter()
    table = measure(sizes, 1 if quick else 3, out / "cost_scaling_rows.json")
    numbers = {"machine": machine(), "cores_used": len(os.sched_getaffinity(0)), "quick": quick,
               "wall_s": time.perf_counter() - start, "rows": {k: {str(n): r for n, r in v.items()} for k, v in table.items()},
               "exponents": {}, "days_for_9e6_steps_at_5832": {}}
    for name, rows in table.items():
        numbers["exponents"][name] = {"vs_N": scaling_exponent(rows, lambda n: n),
                                      "vs_N_log3_N": scaling_exponent(rows, n_log3_n)}
        if "seconds_per_step" in rows.get(5832, {}):
            numbers["days_for_9e6_steps_at_5832"][name] = rows[5832]["seconds_per_step"] * THESIS_STEPS / 86400
    write_results(out / "cost_scaling.json", numbers)
    write_h5(out / "cost_scaling.h5", table)
    plot(out / "cost_scaling.png", table)
    write_summary(out / "cost_scaling.md", summary(numbers, table))
    return {k: v for k, v in numbers.items() if k != "rows"}


def write_h5(path, table):
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        stamp_machine(f)
        for name, rows in table.items():
            group = f.create_group(name.replace("/", "_"))
            timed = sorted(n for n, r in rows.items() if "seconds_per_step" in r)
            group["number"] = np.array(timed, dtype=np.int64)
            group["seconds_per_100_steps"] = np.array([rows[n]["seconds_per_100_steps"] for n in timed])
            group.attrs["skipped"] = json.dumps({str(n): r["skipped"] for n, r in rows.items() if "skipped" in r})
    tmp.replace(path)


def plot(path, table):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    markers = {"contacts only": "x", "direct": "s", "hlc H=2": "^", "hlc H=3": "v", "p3m tol=1e-3": "o",
               "p3m tol=1e-3 every 25": "D"}
    for name, rows in table.items():
        timed = sorted(n for n, r in rows.items() if "seconds_per_step" in r)
        if not timed:
            continue
        ax.loglog(timed, [rows[n]["seconds_per_100_steps"] for n in timed], markers[name] + "-", label=name)
        for n in timed:
            if "particles_per_cell" in rows[n]:
                ax.annotate(f"{rows[n]['particles_per_cell']:.1f}", (n, rows[n]["seconds_per_100_steps"]), fontsize=6,
                            textcoords="offset points", xytext=(3, 3))
    n = np.array([1e3, 1e5])
    direct = table.get("direct", {})
    first = next((direct[k] for k in sorted(direct) if "seconds_per_step" in direct[k]), None)
    if first is not None:
        ax.loglog(n, first["seconds_per_100_steps"] * (n / first["number"]) ** 2, "k--", lw=0.8, label="O(N^2)")
    ax.set(xlabel="N", ylabel="wall seconds per 100 steps",
           title="Fig 3.9: cost of 100 full steps (numbers: particles per cell)")
    ax.legend(fontsize=7)
    save_figure(fig, path)


def summary(numbers, table):
    m = numbers["machine"]
    sizes = sorted({n for rows in table.values() for n in rows})
    lines = [
        "# Cost of a step against N (thesis Fig 3.9, sec 3.8)", "",
        f"Mode: {'quick' if numbers['quick'] else 'full'}; homogeneous periodic gas, nu = 0.076, c_b = 2e8, r = 0.85, "
        f"dt = t_c/50; full step (contacts + long range), jitted blocks timed after their warm-up. Machine: "
        f"{m['cpu']} ({m['simd']}), {numbers['cores_used']} core(s) used, JAX {m['jax']}; {numbers['wall_s']:.0f} s wall. "
        "Nothing else on the machine is controlled (a run on the other core shares its caches and memory "
        "bandwidth): the contact-only row, which should grow about linearly in N, shows the noise.",
        "", "Wall seconds per 100 steps (numbers in brackets: particles per linked cell):", "",
        "| method | " + " | ".join(f"N = {n}" for n in sizes) + " |",
        "|---|" + "---|" * len(sizes),
    ]
    for name, rows in table.items():
        cells = []
        for n in sizes:
            r = rows.get(n, {})
            if "seconds_per_100_steps" in r:
                cell = f"{r['seconds_per_100_steps']:.3g}"
                cell += f" ({r['particles_per_cell']:.2g})" if "particles_per_cell" in r else ""
            else:
                cell = "not run" if not r else "skipped"
            cells.append(cell)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Scaling exponents (least-squares slope of ln t against ln N, and against ln(N log_3 N); "
              "the thesis: direct 2 against N, HLC 1 against N log_3 N while the cells stay sparse):", "",
              "| method | slope vs N | slope vs N log_3 N |", "|---|---|---|"]
    for name, e in numbers["exponents"].items():
        lines.append(f"| {name} | {_fmt(e['vs_N'])} | {_fmt(e['vs_N_log3_N'])} |")
    days = numbers["days_for_9e6_steps_at_5832"]
    if days:
        lines += ["", "The thesis's 9e6-step run at N = 5832 (sec 3.8):", "",
                  "| method | thesis (one 3 GHz processor, 2007) | here | thesis / here |", "|---|---|---|---|"]
        for name, d in days.items():
            thesis = THESIS_DAYS.get(name)
            lines.append(f"| {name} | {f'{thesis:g} days' if thesis else '-'} | {d:.3g} days ({d * 24:.3g} h) | "
                         f"{f'{thesis / d:.0f}x' if thesis else '-'} |")
    skipped = [(name, n, r["skipped"]) for name, rows in table.items() for n, r in rows.items() if "skipped" in r]
    if skipped:
        lines += ["", "Not timed:", ""] + [f"- {name}, N = {n}: {why}" for name, n, why in skipped]
    return "\n".join(lines) + "\n"


def _fmt(value):
    return "-" if value is None else f"{value:.2f}"


def main(argv=None):
    main_for(__doc__, "cost_scaling", run, argv)


if __name__ == "__main__":
    configure_cpu()
    main()
