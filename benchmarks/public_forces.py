"""The public force functions against the same method inside a run (issue 40, item 4).

For each method (direct, hlc, pme, p3m at tolerance 1e-3) and N: the median seconds of the
public call ``granjax.forces.<method>(positions, charges, strength, ...)`` repeated with the
same shapes (after one call that compiles), against the run's own evaluation of the same
method -- the term a scene builds (``Term.for_run``), jitted once, called with the state a
run carries (P3M's and PME's pair list, built at these positions) -- timed in the same
process on the same periodic hard-sphere gas (``benchmarks.longrange.configuration``,
nu = 0.076, unit charges). The first public call (compilation included) is reported too.
Target: ratio (public / in run) <= 1.2. Writes ``public_forces.json``.

    python -m benchmarks.public_forces [--sizes 5832] [--repeats 7]
"""

import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.longrange import RADIUS, configuration
from benchmarks.timing import arguments, machine, median_time
from granjax import forces
from granjax.registry import long_range_method
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu

STRENGTH = -1.0e-3

CALLS = {
    "direct": (lambda x, q, box: forces.direct(x, q, STRENGTH, box=box, periodic=True), {}),
    "hlc": (lambda x, q, box: forces.hlc(x, q, STRENGTH, box=box, periodic=True), {}),
    "pme": (lambda x, q, box: forces.pme(x, q, STRENGTH, box=box), {}),
    "p3m": (lambda x, q, box: forces.p3m(x, q, STRENGTH, box=box, periodic=True, tolerance=1e-3), {"tolerance": 1e-3}),
}


def in_run(name, settings, positions, charges, box):
    """The run's evaluation of method ``name``: a jitted call of its term with its state."""
    method = long_range_method(name)
    term = method.term_class().for_run(method.settings_from(settings, name), box=tuple(box), periodic=True,
                                       positions=positions[None], charges=charges, radius=RADIUS)
    states = term.initial_state(positions[None])
    state = None if states is None else jax.tree_util.tree_map(lambda a: a[0], states)
    evaluate = compiler.jit(lambda x, q, k, s: term(x, q, k, s)[0])
    x, q, k = jnp.asarray(positions), jnp.asarray(charges), jnp.asarray(STRENGTH)
    return lambda: evaluate(x, q, k, state)


def main(argv=None):
    args, out = arguments(__doc__, [5832], argv)
    rows = []
    for number in args.sizes:
        positions, box, _, _ = configuration("periodic", number)
        charges = np.ones(number)
        for name, (call, settings) in CALLS.items():
            start = time.perf_counter()
            public = jax.block_until_ready(call(positions, charges, box))
            first = time.perf_counter() - start
            public_seconds, _ = median_time(lambda c=call, x=positions, q=charges, b=box: c(x, q, b), args.repeats)
            run_seconds, run_force = median_time(in_run(name, settings, positions, charges, box), args.repeats)
            difference = float(np.linalg.norm(np.asarray(public) - np.asarray(run_force)) / np.linalg.norm(run_force))
            row = {"N": number, "method": name, "first_call_seconds": first, "public_seconds": public_seconds,
                   "in_run_seconds": run_seconds, "ratio": public_seconds / run_seconds,
                   "relative_force_difference": difference}
            rows.append(row)
            print(json.dumps(row), flush=True)
    report = {"benchmark": "public_forces", "machine": machine(), "repeats": args.repeats,
              "baseline": "the same method's run term, jitted, with its run state, in the same process", "rows": rows}
    (out / "public_forces.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    configure_cpu()
    main()
