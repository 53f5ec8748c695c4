"""Time per step of the contact-only gas against a plain jax-md spring-dashpot step.

Both step the same configuration (nu = 0.076, periodic, r = 0.9, dt = t_c/50) with jax-md cell
lists; the baseline is what a jax-md user writes: ``partition.neighbor_list`` (Sparse,
``dr_threshold`` = skin), ``nbrs.update`` every step, a dashpot force from the half-step
velocity, velocity Verlet. Medians over repeats after jit warm-up; particle-steps per second
and the ratio to the baseline go to ``benchmarks/out/contact_step.json`` and a PNG.

    python -m benchmarks.contact_step [--sizes 1000 10000 100000] [--steps 200] [--repeats 5]
"""

import argparse
import json
import os
import pathlib
import platform

import jax
import jax.numpy as jnp

import granjax
from benchmarks.timing import median_time, scene_step_time


def granjax_step_time(number, steps, repeats):
    scene = granjax.demo_scene().replace(particles={"number": number})
    seconds, position = scene_step_time(scene, steps, repeats)
    return seconds, position, scene


def jax_md_step_time(position, scene, steps, repeats):
    # imported here: jax-md's full import runs JAX computations, after which granjax's XLA
    # flags (set at its import) could no longer act on this process
    from jax_md import partition, space

    p = scene.particles
    box = p.box_side
    displacement, shift = space.periodic(box)
    diameter = 2 * p.radius
    law = granjax.SpringDashpot.from_restitution(scene.contact.restitution, scene.contact.contact_time)
    m_red = p.mass / 2
    k, gamma = float(law.stiffness(m_red)), float(law.damping(m_red))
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

    @jax.jit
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
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for number in args.sizes:
        ours, position, scene = granjax_step_time(number, args.steps, args.repeats)
        base, overflow = jax_md_step_time(position, scene, args.steps, args.repeats)
        rows.append({"N": number, "granjax_s_per_step": ours, "jax_md_s_per_step": base,
                     "granjax_particle_steps_per_s": number / ours, "jax_md_particle_steps_per_s": number / base,
                     "speedup_vs_jax_md": base / ours, "jax_md_overflowed": overflow})
        print(json.dumps(rows[-1]))
    report = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "jax": jax.__version__,
                          "device": str(jax.devices()[0])},
              "steps": args.steps, "repeats": args.repeats, "rows": rows}
    (out / "contact_step.json").write_text(json.dumps(report, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["N"] for r in rows]
    plt.loglog(n, [r["granjax_particle_steps_per_s"] for r in rows], "o-", label="granjax")
    plt.loglog(n, [r["jax_md_particle_steps_per_s"] for r in rows], "s--", label="plain jax-md step")
    plt.xlabel("N")
    plt.ylabel("particle-steps / s")
    plt.legend()
    plt.title("contact-only step, nu = 0.076")
    plt.savefig(out / "contact_step.png", dpi=120)


if __name__ == "__main__":
    main()
