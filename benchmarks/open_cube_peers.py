"""P3M against pytreegrav in the open cube, timed alternately in one process (issue 16, item 5).

The configuration is the hard-sphere gas between walls (``benchmarks.longrange.configuration``,
nu = 0.076) at N = 1e5 by default. P3M at ``--tolerance`` (default 1e-3) in float64 and in
float32 (each structure chosen and checked by :func:`granjax.forces.p3m.for_tolerance`) and
pytreegrav at ``--theta`` with the monopole and the quadrupole tree (both cores) are called in
turn, ``--repeats`` rounds of two calls each after a warm-up, so that the host's drift falls on
all of them alike; the report gives the medians, each method's ratio to the quadrupole tree,
and every method's relative RMS force error against the direct sum on 2048 sampled targets
(over the RMS direct force on them). Writes ``open_cube_peers.json``.

    python -m benchmarks.open_cube_peers [--sizes 100000] [--repeats 7] [--tolerance 1e-3] [--theta 0.7]
"""

import json
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.longrange import configuration
from benchmarks.timing import arguments, machine
from granjax.forces.direct import direct_on
from granjax.forces.p3m import compiled, for_tolerance
from granjax.runtime.host import configure_cpu

SAMPLES = 2048


def methods(positions, box, tolerance, theta):
    """name -> (parameters, callable returning forces [N, 3] at unit charges and strength)."""
    n = len(positions)
    found = {}
    for precision in ("float64", "float32"):
        structure, sampled = for_tolerance(positions, np.ones(n), 1.0, box=box,
                                           tolerance=tolerance, precision=precision)
        fn = compiled(structure)
        device = (jnp.asarray(positions), jnp.ones(n))
        found[f"p3m tol={tolerance:g} {precision}"] = (
            {"spacing": structure.spacing, "cutoff": structure.cutoff, "order": structure.order,
             "sampled_error": sampled}, lambda fn=fn, device=device: fn(*device, 1.0)[0])
    import pytreegrav

    points, masses = np.array(positions), np.ones(n)  # copies: pytreegrav writes into its inputs
    for quadrupole in (False, True):
        # pytreegrav's acceleration with G = 1 is -sum_j m_j (x_i - x_j) / r^3: our force at k = 1
        found[f"pytreegrav theta={theta:g} {'quadrupole' if quadrupole else 'monopole'}"] = (
            {"theta": theta, "quadrupole": quadrupole},
            lambda quadrupole=quadrupole: pytreegrav.Accel(points, masses, G=1.0, theta=theta, method="tree",
                                                           parallel=True, quadrupole=quadrupole))
    return found


def main(argv=None):
    args, out = arguments(__doc__, [100_000], argv, extra=lambda parser: (
        parser.add_argument("--tolerance", type=float, default=1e-3),
        parser.add_argument("--theta", type=float, default=0.7)))
    rows = []
    for number in args.sizes:
        positions, box, _, _ = configuration("open", number)
        targets = np.sort(np.random.default_rng(1).choice(number, min(SAMPLES, number), replace=False))
        exact = np.asarray(direct_on(jnp.asarray(targets), jnp.asarray(positions), jnp.ones(number), 1.0))
        scale = np.sqrt(np.mean(np.sum(exact**2, axis=1)))
        found = methods(positions, tuple(box), args.tolerance, args.theta)
        samples = {name: [] for name in found}
        errors = {}
        for name, (_, fn) in found.items():  # warm-up (compilation, pytreegrav's numba) and errors
            force = np.asarray(jax.block_until_ready(fn()))
            errors[name] = float(np.sqrt(np.mean(np.sum((force[targets] - exact) ** 2, axis=1))) / scale)
        for _ in range(args.repeats):
            for name, (_, fn) in found.items():
                for _ in range(2):
                    start = time.perf_counter()
                    jax.block_until_ready(fn())
                    samples[name].append(time.perf_counter() - start)
        baseline = statistics.median(samples[f"pytreegrav theta={args.theta:g} quadrupole"])
        for name, (parameters, _) in found.items():
            seconds = statistics.median(samples[name])
            rows.append({"N": number, "method": name, "seconds": seconds, "ratio_to_quadrupole_tree": seconds / baseline,
                         "rms_error": errors[name], **parameters})
            print(json.dumps(rows[-1]), flush=True)
    report = {"machine": machine(), "repeats": args.repeats, "tolerance": args.tolerance, "theta": args.theta,
              "rows": rows}
    (out / "open_cube_peers.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    configure_cpu()
    main()
