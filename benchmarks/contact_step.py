"""Time per step of the contact-only gas against a plain jax-md step and LAMMPS.

All step the same configuration (nu = 0.076, periodic, r = 0.9, dt = t_c/50, skin d/2).
Peers, timed in the same process:
- jax-md: what a jax-md user writes, ``partition.neighbor_list`` (Sparse, ``dr_threshold`` =
  skin), ``nbrs.update`` every step, a dashpot force from the half-step velocity, velocity Verlet;
- LAMMPS (``--lammps``, the ``peers`` extra): pair gran/hooke with granjax's k and gamma, the same
  positions and velocities, ``--lammps-ranks`` MPI ranks (benchmarks/lammps_peer.py), timed without diagnostics
  (the difference of two run lengths; the run with its per-step contact count beside it). Its
  physics is checked
  against granjax's over the timed steps: collisions (LAMMPS's estimated from the contact time)
  and kinetic-energy loss, each with its Poisson error.
Equal cores: run the whole benchmark under ``taskset -c 0`` and both use one core, or on two
cores with ``--lammps-ranks 2`` (the JSON's machine line says how many cores the process could
use). A block should hold enough steps for
the lists' rebuilds to take their share (~one every 100-200 steps here): ``--steps 2000``.
Medians over repeats after jit warm-up; particle-steps per second and the ratios go to
``benchmarks/out/contact_step.json`` and a PNG.

    python -m benchmarks.contact_step [--sizes 1000 10000 100000] [--steps 200] [--repeats 5] [--lammps]
                                      [--lammps-ranks 1]
"""

import argparse
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

import granjax
from benchmarks.timing import median_time, scene_step_run
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu, machine


def granjax_step_time(number, steps, repeats):
    """(seconds per step, start states, end states, scene) of the demo gas with ``number`` particles."""
    scene = granjax.demo_scene().replace(particles={"number": number})
    seconds, start, end, _ = scene_step_run(scene, steps, repeats)
    return seconds, start, end, scene


def law_coefficients(scene):
    """(k [N/m], gamma [kg/s]) of the scene's calibrated law for a pair of equal spheres."""
    p = scene.particles
    law = granjax.SpringDashpot.from_restitution(scene.contact.restitution, scene.contact.contact_time)
    return float(law.stiffness(p.mass / 2)), float(law.damping(p.mass / 2))


def lammps_row(start, end, scene, steps, repeats, ranks=1):
    """LAMMPS's seconds per step (median of ``repeats`` runs from granjax's start) and the
    physics of both over the timed steps."""
    import statistics

    from benchmarks import lammps_peer

    p = scene.particles
    stiffness, damping = law_coefficients(scene)
    runs = [lammps_peer.contact_run(start.position[0], start.velocity[0], box=p.box_side, radius=p.radius,
                                    mass=p.mass, stiffness=stiffness, damping=damping, time_step=scene.time_step,
                                    skin=scene.integration.skin * 2 * p.radius, steps=steps,
                                    contact_time=scene.contact.contact_time, ranks=ranks) for _ in range(repeats)]
    ours_before = float(granjax.analysis.observables.kinetic_energy(start.velocity[0], start.mass[0]))
    ours_after = float(granjax.analysis.observables.kinetic_energy(end.velocity[0], end.mass[0]))
    theirs = runs[0]
    collisions = int(end.collisions[0] - start.collisions[0])
    return {
        "lammps_ranks": ranks,
        "lammps_s_per_step": statistics.median(r["seconds_per_step"] for r in runs),
        "lammps_with_contact_count_s_per_step": statistics.median(r["seconds"] for r in runs) / steps,
        "granjax_collisions": collisions,
        "lammps_collisions_from_contact_time": theirs["collisions"],
        # Poisson error of the difference of two counts of about this size
        "collisions_sigma": float(np.sqrt(collisions + theirs["collisions"])),
        "granjax_energy_loss": 1.0 - ours_after / ours_before,
        "lammps_energy_loss": 1.0 - theirs["kinetic_energy_after"] / theirs["kinetic_energy_before"],
        "lammps_energy_before_over_granjax": theirs["kinetic_energy_before"] / ours_before,
    }


def jax_md_step_time(position, scene, steps, repeats):
    # imported here: jax-md's full import runs JAX computations, after which granjax's XLA
    # flags (set at its import) could no longer act on this process
    from jax_md import partition, space

    p = scene.particles
    box = p.box_side
    displacement, shift = space.periodic(box)
    diameter = 2 * p.radius
    k, gamma = law_coefficients(scene)
    dt = scene.time_step
    neighbor_fn = partition.neighbor_list(displacement, box, diameter, dr_threshold=scene.integration.skin * diameter,
                                          format=partition.Sparse)
    nbrs = neighbor_fn.allocate(position)

    def force(R, V, nbrs):
        i, j = nbrs.idx
        mask = i < R.shape[0]
        dR = space.map_bond(displacement)(R[i], R[j % R.shape[0]])
        r = jnp.linalg.norm(dR, axis=1)
        n = dR / jnp.where(mask & (r > 0), r, 1.0)[:, None]
        overlap = jnp.where(mask, diameter - r, -1.0)
        rate = -jnp.sum((V[i] - V[j % R.shape[0]]) * n, axis=1)
        f = jnp.where(overlap > 0, jnp.maximum(k * overlap + gamma * rate, 0.0), 0.0)
        return jax.ops.segment_sum(f[:, None] * n, i, R.shape[0])

    @compiler.jit
    def run(R, V, nbrs):
        def body(_, c):
            R, V, F, nbrs = c
            V = V + 0.5 * dt * F / p.mass
            R = shift(R, V * dt)
            nbrs = nbrs.update(R)
            F = force(R, V, nbrs)
            V = V + 0.5 * dt * F / p.mass
            return R, V, F, nbrs
        return jax.lax.fori_loop(0, steps, body, (R, V, jnp.zeros_like(R), nbrs))

    V = jnp.zeros_like(position) + 0.01
    seconds, out = median_time(lambda: run(position, V, nbrs), repeats)
    return seconds / steps, bool(out[3].did_buffer_overflow)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="benchmarks/out")
    parser.add_argument("--lammps", action="store_true", help="time LAMMPS too (the peers extra)")
    parser.add_argument("--lammps-ranks", type=int, default=1, help="MPI ranks LAMMPS runs on (as many as our cores)")
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for number in args.sizes:
        ours, start, end, scene = granjax_step_time(number, args.steps, args.repeats)
        base, overflow = jax_md_step_time(start.position[0], scene, args.steps, args.repeats)
        row = {"N": number, "granjax_s_per_step": ours, "jax_md_s_per_step": base,
               "granjax_particle_steps_per_s": number / ours, "jax_md_particle_steps_per_s": number / base,
               "speedup_vs_jax_md": base / ours, "jax_md_overflowed": overflow}
        if args.lammps:
            row.update(lammps_row(start, end, scene, args.steps, args.repeats, args.lammps_ranks))
            row["lammps_particle_steps_per_s"] = number / row["lammps_s_per_step"]
            row["speed_vs_lammps"] = row["lammps_s_per_step"] / ours
        rows.append(row)
        print(json.dumps(rows[-1]))
    report = {"machine": {**machine(), "device": str(jax.devices()[0])},
              "steps": args.steps, "repeats": args.repeats, "rows": rows}
    (out / "contact_step.json").write_text(json.dumps(report, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["N"] for r in rows]
    plt.loglog(n, [r["granjax_particle_steps_per_s"] for r in rows], "o-", label="granjax")
    plt.loglog(n, [r["jax_md_particle_steps_per_s"] for r in rows], "s--", label="plain jax-md step")
    if args.lammps:
        plt.loglog(n, [r["lammps_particle_steps_per_s"] for r in rows], "^:", label=f"LAMMPS gran/hooke, {args.lammps_ranks} rank(s)")
    plt.xlabel("N")
    plt.ylabel("particle-steps / s")
    plt.legend()
    plt.title("contact-only step, nu = 0.076")
    plt.savefig(out / "contact_step.png", dpi=120)


if __name__ == "__main__":
    configure_cpu()
    main()
