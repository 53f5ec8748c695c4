"""Where a contact step's time goes, and the floor the memory bandwidth sets.

For each configuration (members x N, the demo gas: nu = 0.076, skin d/2) one jitted block of
steps is traced with ``jax.profiler`` (a Perfetto trace, no TensorBoard needed) and every
XLA kernel is put in the phase whose ``jax.named_scope`` it carries: drift, rebuild_check,
rebuild (the jax-md cell list, taken when some particle moved skin/2), candidates (all candidate
pairs: squared distances, touching, within reach), compaction, law (on the pairs within
reach), scatter, kick (the rest of the second half kick) and loop (records, loop control).
The tracer adds a fixed cost to every kernel, so the shares are of the traced kernel time;
the wall time per step is measured untraced.

The floor: the bytes one step must move at least (per particle: read position, velocity,
force, mass, radius and the list's reference position, write position, velocity and force;
per candidate pair: its two indices, the two gathered rows of position and radius, its
touching flag) over the memory bandwidth measured here (a large a*x + y, read 2, write 1).

    python -m benchmarks.profile_step [--configs 16x200 1x1000 1x10000 1x100000] [--steps 200]
"""

import argparse
import json
import pathlib

import jax
import jax.numpy as jnp

import granjax
from benchmarks.timing import median_time, scene_step_run, traced_phases, write_report
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu, machine

PHASES = ("rebuild_check", "rebuild", "drift", "candidates", "compaction", "law", "scatter", "kick")
INNERMOST_FIRST = ("candidates", "compaction", "law", "scatter", *PHASES[:3], "kick")  # scopes nest in kick
BYTES_PER_PARTICLE = 8 * (3 + 3 + 3 + 1 + 1 + 3) + 8 * (3 + 3 + 3)
BYTES_PER_PAIR = 2 * 4 + 2 * 8 * 4 + 1


def bandwidth(repeats=5):
    """Sustained memory bandwidth [B/s] of a large a*x + y (2 reads, 1 write per element)."""
    x, y = jnp.ones(2**25), jnp.ones(2**25)
    fn = compiler.jit(lambda x, y: 1.0000001 * x + y)
    seconds, _ = median_time(lambda: fn(x, y), repeats)
    return 3 * x.nbytes / seconds


def profile(members, number, steps):
    scene = granjax.demo_scene().replace(particles={"number": number}, ensemble={"members": members})
    seconds, states, _, integrator = scene_step_run(scene, steps, 3)
    from granjax import runner
    from granjax.dynamics import simulation
    from granjax.runtime.sharding import member_mesh_of

    neighbors = integrator.allocate(states)
    params = runner.parameters(scene)
    block = simulation._block_fn(integrator, steps, 1, member_mesh_of(states))
    by_phase, kernels = traced_phases(block, (states, neighbors, params), INNERMOST_FIRST, "loop")
    total = sum(by_phase.values())
    particles = members * number
    pairs = integrator.search.capacity(neighbors) * members
    return {
        "members": members, "N": number, "seconds_per_step": seconds,
        "ns_per_particle_step": 1e9 * seconds / particles,
        "kernels_per_step": kernels / steps,
        "share": {phase: by_phase[phase] / total for phase in (*PHASES, "loop")},
        "bytes_per_step_floor": BYTES_PER_PARTICLE * particles + BYTES_PER_PAIR * pairs,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", nargs="+", default=["16x200", "1x1000", "1x10000", "1x100000"])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--out", default="benchmarks/out")
    args = parser.parse_args(argv)
    rate = bandwidth()
    rows = []
    for config in args.configs:
        members, number = map(int, config.split("x"))
        row = profile(members, number, args.steps)
        row["floor_seconds_per_step"] = row["bytes_per_step_floor"] / rate
        row["over_floor"] = row["seconds_per_step"] / row["floor_seconds_per_step"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {"machine": {**machine(), "devices": len(jax.devices())}, "bandwidth_bytes_per_s": rate, "rows": rows}
    write_report(out, "profile_step", report, table(report))


def table(report):
    """The markdown table of a report: the bandwidth, then one row per configuration."""
    header = "| members x N | ns / particle-step | kernels / step | " + " | ".join((*PHASES, "loop")) + " | floor ns | x floor |"
    lines = [f"bandwidth {report['bandwidth_bytes_per_s'] / 1e9:.1f} GB/s", "", header, "|" + "---|" * (len(PHASES) + 6)]
    for r in report["rows"]:
        shares = " | ".join(f"{100 * r['share'][p]:.0f} %" for p in (*PHASES, "loop"))
        floor = 1e9 * r["floor_seconds_per_step"] / (r["members"] * r["N"])
        lines.append(f"| {r['members']} x {r['N']} | {r['ns_per_particle_step']:.1f} | {r['kernels_per_step']:.0f} | "
                     f"{shares} | {floor:.1f} | {r['over_floor']:.1f} |")
    return lines


if __name__ == "__main__":
    configure_cpu()
    main()
