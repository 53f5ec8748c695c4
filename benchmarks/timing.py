"""Timing helper shared by the benchmarks: median wall time after a jit warm-up call."""

import statistics
import time

import jax


def median_time(fn, repeats):
    """(median seconds of ``fn()`` over ``repeats`` calls after one warm-up, last result)."""
    result = jax.block_until_ready(fn())
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = jax.block_until_ready(fn())
        samples.append(time.perf_counter() - start)
    return statistics.median(samples), result
