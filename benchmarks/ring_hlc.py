"""Flat HLC against the direct sum in the thesis ring (Fig 5.5): time per step, force error, T_g drift.

The ring of thesis ch. 5 (N = 4728, H = 4, 81 x 81 x 1 cells, walls, r = 0.9, dt = 0.08 s) with
self-gravity c_e = -1e5 and -5e5. Per method: the median time of a jitted block of steps (after
warm-up, ratio to the contact-only step timed in the same process); the RMS force error of HLC
against the direct sum at the initial configuration; and, after a short run from the same start,
the relative deviation of T_g (eq 5.2) and of the dispersion about the Kepler flow between HLC
and direct. The thesis ran several orbits (~2e5 steps each); a short run shows the start of the
divergence only.

    python -m benchmarks.ring_hlc [--number 4728] [--run-steps 1000] [--repeats 3]
"""

import argparse
import json
import pathlib

import jax
import numpy as np

from benchmarks.timing import median_time
from granjax import rings
from granjax.dynamics import simulation
from granjax.forces import direct, hlc
from granjax.runtime.host import configure_cpu, machine


def variants(number):
    base = rings.thesis_ring(number=number)
    rows = {"contacts only": base}
    for c in (-1e5, -5e5):
        rows[f"direct c_e={c:g}"] = base.replace(self_gravity=c, long_range="direct")
        rows[f"hlc m c_e={c:g}"] = base.replace(self_gravity=c, long_range="hlc", order="m")
        rows[f"hlc m+q c_e={c:g}"] = base.replace(self_gravity=c, long_range="hlc", order="m+q")
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--number", type=int, default=4728)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--run-steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="benchmarks/out")
    args = parser.parse_args(argv)
    rows, finals = {}, {}
    for name, scene in variants(args.number).items():
        run = rings.prepare_ring(scene)
        block = simulation._block_fn(run.integrator, args.steps, 1)
        seconds, _ = median_time(lambda: block(run.states, run.neighbors, run.params), args.repeats)
        rows[name] = {"seconds_per_step": seconds / args.steps}
        if scene.self_gravity:
            _, snapshots, _ = rings.run_ring(run, args.run_steps * scene.time_step, record_every=50, snapshots=1)
            finals[name] = snapshots[-1]
            if scene.long_range == "hlc":
                position = np.asarray(run.states.position[0])
                charges = np.full(len(position), scene.particle_mass)
                box = (scene.box_side, scene.box_side, scene.box_height)
                exact = direct(position, charges, scene.strength)
                approx = hlc(position, charges, scene.strength, box=box, periodic=False, levels=scene.levels,
                             order=scene.order, flat=True)
                rows[name]["force_rms_error"] = float(np.sqrt(np.mean(np.sum((approx - exact) ** 2, 1))
                                                              / np.mean(np.sum(exact**2, 1))))
        print(name, json.dumps(rows[name]), flush=True)
    contact = rows["contacts only"]["seconds_per_step"]
    central = rings.thesis_ring().central
    for name, row in rows.items():
        row["ratio_to_contacts_only"] = row["seconds_per_step"] / contact
        if name.startswith("hlc"):
            c = name.split("c_e=")[1]
            reference = rows[f"direct c_e={c}"]
            row["ratio_to_direct"] = row["seconds_per_step"] / reference["seconds_per_step"]
            _, p_h, v_h = finals[name]
            _, p_d, v_d = finals[f"direct c_e={c}"]
            row["temperature_deviation"] = float(rings.ring_temperature(v_h[0]) / rings.ring_temperature(v_d[0]) - 1)
            row["kepler_dispersion_deviation"] = float(
                rings.kepler_dispersion(p_h[0], v_h[0], central) / rings.kepler_dispersion(p_d[0], v_d[0], central) - 1)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {"machine": {**machine(), "device": str(jax.devices()[0])},
              "number": args.number, "run_steps": args.run_steps, "rows": rows}
    (out / "ring_hlc.json").write_text(json.dumps(report, indent=2))
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    configure_cpu()
    main()
