"""The direct sum's cost per pair (issue 16, item 4: at most 1 ns per pair in float64, N >= 5832).

The configuration is the periodic hard-sphere gas (``benchmarks.longrange.configuration``,
nu = 0.076, unit charges); the direct sum's work does not depend on where the particles are,
only on N. For each N, image convention ("open": all pairs; "minimum_image": the periodic
nearest image) and precision, seconds per evaluation of :func:`granjax.forces.direct.pair_sum`
(median of ``--repeats`` calls after a warm-up), as nanoseconds per ordered pair (N^2 of them).

The baseline, timed in the same process on the same inputs, is the same kernel with XLA's own
float64 ``rsqrt`` for 1/r in place of :func:`granjax.forces.kernel.reciprocal_sqrt`: what the
loop costs when the compiler is left to choose. Its forces agree with ours to ~1e-15 (reported).
Writes ``direct_kernel.json``.

    python -m benchmarks.direct_kernel [--sizes 5832 10000 20000] [--repeats 7]
"""

import importlib
import json
from contextlib import contextmanager

import jax
import jax.numpy as jnp

from benchmarks.longrange import configuration
from benchmarks.timing import arguments, machine, median_time
from granjax.forces.direct import pair_sum
from granjax.runtime import compiler
from granjax.runtime.host import configure_cpu

kernel = importlib.import_module("granjax.forces.kernel")


@contextmanager
def xla_rsqrt():
    """Functions traced inside use XLA's rsqrt for 1/r (the baseline)."""
    ours = kernel.reciprocal_sqrt
    kernel.reciprocal_sqrt = jax.lax.rsqrt
    try:
        yield
    finally:
        kernel.reciprocal_sqrt = ours


def main(argv=None):
    args, out = arguments(__doc__, [5832, 10000, 20000], argv)
    rows = []
    for number in args.sizes:
        positions, box, _, _ = configuration("periodic", number)
        for images in ("open", "minimum_image"):
            for precision in ("float64", "float32"):
                x = jnp.asarray(positions, precision)
                c = jnp.ones(number, precision)
                side = None if images == "open" else tuple(box)

                def evaluate(x, c):
                    return pair_sum(x, c, jnp.asarray(1.0, x.dtype), box=side, images=images)

                ours = compiler.jit(evaluate)
                seconds, (force, _) = median_time(lambda: ours(x, c), args.repeats)
                row = {"N": number, "images": images, "precision": precision, "seconds": seconds,
                       "ns_per_pair": seconds / number**2 * 1e9}
                if precision == "float64":
                    with xla_rsqrt():
                        baseline = compiler.jit(lambda x, c: evaluate(x, c))  # a new function: traced anew
                        jax.block_until_ready(baseline(x, c))  # traced with XLA's rsqrt
                    base_seconds, (base_force, _) = median_time(lambda: baseline(x, c), args.repeats)
                    scale = float(jnp.sqrt(jnp.mean(jnp.sum(base_force**2, axis=1))))
                    row.update(xla_rsqrt_seconds=base_seconds, ratio_to_xla_rsqrt=seconds / base_seconds,
                               difference_to_xla_rsqrt=float(jnp.max(jnp.abs(force - base_force))) / scale)
                rows.append(row)
                print(json.dumps(row), flush=True)
    report = {"machine": machine(), "repeats": args.repeats, "rows": rows}
    (out / "direct_kernel.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    configure_cpu()
    main()
