"""What importing granjax sets up for the process (granjax/__init__.py)."""

import os
import subprocess
import sys

import pytest

# a fresh process, as a user's script is: pytest's workers have threads, and so arenas, of
# their own before granjax is imported
_FAULTS_PER_CALL = """
import resource
import granjax
import jax
import jax.numpy as jnp

fn = jax.jit(lambda x: jnp.sum(jax.lax.optimization_barrier(2.0 * x)))
x = jnp.ones(2**23)
assert fn.lower(x).compile().memory_analysis().temp_size_in_bytes >= 2**26
jax.block_until_ready(fn(x))
# the heap settles over the first ~10-20 calls (how many varies); the fewest faults of eight
# windows of five calls is the settled state
windows = []
for _ in range(8):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(5):
        jax.block_until_ready(fn(x))
    windows.append((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 5)
print(min(windows))
"""


def _faults_per_call(**environment):
    result = subprocess.run([sys.executable, "-c", _FAULTS_PER_CALL], capture_output=True, text=True, check=True,
                            env={**os.environ, **environment})
    return float(result.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's allocator is tuned on Linux only")
def test_a_large_temporary_buffer_is_reused_not_faulted_in_on_every_call():
    # 64 MB of temporaries, twice glibc's largest mmap threshold: served by mmap and unmapped on
    # free, every call faults in all 16384 of its 4 kB pages again (the control)
    pages = 2**26 / 4096
    assert _faults_per_call() < 0.1 * pages
    assert _faults_per_call(GRANJAX_KEEP_ALLOCATOR="1") > 0.5 * pages
