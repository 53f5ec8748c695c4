"""The thesis ring in granjax and in the peer code REBOUND: energy, temperature and time per orbit.

Both codes start from the same state (granjax's Keplerian ring of thesis ch. 5: N = 4728 around
the central body G M_c = 1.14e-10 m^3/s^2, no self-gravity) and step it with dt = 0.08 s for the
same time. granjax: linear spring-dashpot contacts (restitution r, contact time t_c), velocity
Verlet, jax-md cell lists. REBOUND (optional peer, ``pip install rebound``; the ``peers`` extra):
instantaneous hard-sphere collisions with the same r, leapfrog, tree collision search, only the
central body gravitates (N_active = 1). Reported per code: wall seconds per step (median of
repeats after warm-up, and as a ratio to granjax timed in the same process), the time one Kepler
orbit would take, the change of the mechanical energy (kinetic + central potential [+ elastic])
per orbit relative to |E(0)|, the change of T_g (eq 5.2) and the collisions per particle. The
collision models differ (soft contacts of finite duration against instantaneous ones), so the
energies agree only to the extent that the collision statistics do: this compares codes, not
numerics of one model.

    python -m benchmarks.ring_rebound [--number 4728] [--steps 2000] [--repeats 3] [--restitution 0.9]
"""

import argparse
import json
import pathlib
import statistics
import time

import jax
import numpy as np

from granjax import rings
from granjax.analysis import records
from granjax.dynamics import simulation
from granjax.forces import GRAVITATIONAL_CONSTANT
from granjax.runtime.host import configure_cpu, machine


def granjax_run(scene, steps, repeats):
    """((seconds per step, energy (start, end), T_g (start, end), collisions per particle), initial
    positions, initial velocities) of granjax."""
    run = rings.prepare_ring(scene)
    block = simulation._block_fn(run.integrator, steps, 1)
    samples, result = [], None
    for _ in range(repeats + 1):  # the first call compiles
        start = time.perf_counter()
        result = block(run.states, run.neighbors, run.params)
        result[0].position.block_until_ready()
        samples.append(time.perf_counter() - start)
    states, neighbors, _ = result
    if run.integrator.search.overflowed(neighbors):
        raise RuntimeError("ring_rebound: the neighbour list overflowed; rerun with fewer steps per block")

    def energy(s):
        values = records.observe(s)
        return float(values["kinetic_energy"] + values["external_energy"] + values["elastic_energy"])

    first, last = (jax.tree_util.tree_map(lambda x: x[0], s) for s in (run.states, states))
    measured = (statistics.median(samples[1:]) / steps, (energy(first), energy(last)),
                (rings.ring_temperature(np.asarray(first.velocity)), rings.ring_temperature(np.asarray(last.velocity))),
                2.0 * float(last.collisions) / scene.number)
    return measured, np.asarray(first.position), np.asarray(first.velocity)


def rebound_run(scene, position, velocity, steps, repeats):
    """The same quantities from REBOUND, started from granjax's initial state."""
    import rebound

    centre = np.asarray(scene.central.centre)
    g = GRAVITATIONAL_CONSTANT
    samples, outcome = [], None
    for _ in range(repeats + 1):  # the first run warms the caches, as for granjax
        sim = rebound.Simulation()
        sim.G = g
        sim.integrator = "leapfrog"
        sim.dt = scene.time_step
        sim.root_size = 1.2 * scene.box_side  # one tree root box around the ring
        sim.N_root_x = sim.N_root_y = sim.N_root_z = 1
        sim.boundary = "open"
        sim.collision = "tree"
        sim.collision_resolve = "hardsphere"
        restitution = scene.restitution
        sim.coefficient_of_restitution = lambda _sim, _speed: restitution  # constant, as the linear dashpot's
        sim.add(m=scene.central_parameter / g, r=scene.central_radius)
        for x, v in zip(position - centre, velocity):
            sim.add(m=scene.particle_mass, r=scene.particle_radius, x=x[0], y=x[1], z=x[2], vx=v[0], vy=v[1], vz=v[2])
        sim.N_active = 1
        sim.collisions_log_n = 0
        start_state = state_of(sim, scene)
        start = time.perf_counter()
        sim.steps(steps)
        samples.append(time.perf_counter() - start)
        outcome = (start_state, state_of(sim, scene), sim.collisions_log_n)
    (e0, t0), (e1, t1), collisions = outcome
    return statistics.median(samples[1:]) / steps, (e0, e1), (t0, t1), 2.0 * collisions / scene.number


def state_of(sim, scene):
    """(kinetic + central potential energy [J], T_g of eq 5.2) of a REBOUND ring."""
    xyz = np.zeros((sim.N, 3))
    vxyz = np.zeros((sim.N, 3))
    sim.serialize_particle_data(xyz=xyz, vxvyvz=vxyz)
    x, v = xyz[1:] - xyz[0], vxyz[1:] - vxyz[0]
    kinetic = 0.5 * scene.particle_mass * np.sum(v**2)
    potential = -scene.central_parameter * scene.particle_mass * np.sum(1.0 / np.linalg.norm(x, axis=1))
    return float(kinetic + potential), float(rings.ring_temperature(v))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--number", type=int, default=4728)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--restitution", type=float, default=0.9)
    parser.add_argument("--out", default="benchmarks/out")
    args = parser.parse_args(argv)
    scene = rings.thesis_ring(number=args.number, restitution=args.restitution)
    per_orbit = scene.kepler_period / scene.time_step
    ours, position, velocity = granjax_run(scene, args.steps, args.repeats)
    peer = rebound_run(scene, position, velocity, args.steps, args.repeats)
    rows = {}
    for name, (seconds, energy, temperature, collisions) in (("granjax", ours), ("rebound", peer)):
        rows[name] = {
            "seconds_per_step": seconds, "seconds_per_orbit": seconds * per_orbit,
            "ratio_to_granjax": seconds / ours[0],
            "energy_change_per_orbit": (energy[1] - energy[0]) / abs(energy[0]) * per_orbit / args.steps,
            "temperature_ratio": temperature[1] / temperature[0], "collisions_per_particle": collisions,
        }
    import rebound

    result = {"machine": {**machine(), "device": str(jax.devices()[0])},
              "rebound": rebound.__version__, "number": args.number, "steps": args.steps,
              "orbits": args.steps / per_orbit, "restitution": args.restitution, "rows": rows}
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "ring_rebound.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    configure_cpu()
    main()
