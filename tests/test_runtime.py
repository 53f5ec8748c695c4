"""What granjax does to the process: nothing on import (beyond x64), the CPU set-up only when asked.

Every check runs in a fresh interpreter, as a user's script is: pytest's workers have their
own devices, threads and arenas before any test runs.
"""

import json
import os
import subprocess
import sys

import pytest

# A user's own JAX work in a process: the environment and devices it sees, and three jitted
# computations whose float results depend on what XLA may do (printed as exact hex):
# (a + b) - a at a = 1e16, b = 1 is 0 when added in order and 1 when reassociated; x * 0.0 at
# x = -1 is -0.0 unless signed zeros are ignored; a sum over values spanning 16 decades
# depends on the order of its additions.
_USER_WORK = """
import json, os, sys
if sys.argv[1] == "with granjax":
    import granjax
    from granjax.boundary import Boundary
    from granjax.initial import random_gas
import jax, jax.numpy as jnp
jax.config.update("jax_enable_x64", True)
if sys.argv[1] == "with granjax":  # granjax's own compiled steps run first, in the same process
    jax.block_until_ready(random_gas(jax.random.PRNGKey(0), jnp.full(64, 0.05), Boundary("periodic", (1.0,) * 3)))
values = jnp.asarray([1e16, 1.0, -1e16, 1.0] * 256) * jnp.linspace(1.0, 1.1, 1024)
print(json.dumps({
    "XLA_FLAGS": os.environ.get("XLA_FLAGS"),
    "devices": len(jax.devices()),
    "reassociation": float(jax.jit(lambda a, b: (a + b) - a)(1e16, 1.0)).hex(),
    "signed_zero": float(jax.jit(lambda x: x * 0.0)(-1.0)).hex(),
    "ordered_sum": float(jax.jit(jnp.sum)(values)).hex(),
}))
"""


def _fresh(script, *args, **environment):
    result = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, check=True,
                            env={**os.environ, **environment})
    return result.stdout.strip().splitlines()[-1]


def test_import_leaves_the_users_jax_as_it_was():
    """After importing granjax and running one of its force sums, a user's XLA_FLAGS, device
    count and jitted arithmetic are bit for bit those of a process without granjax."""
    environment = {"XLA_FLAGS": "--xla_cpu_multi_thread_eigen=true"}  # a user's own flag survives
    without = json.loads(_fresh(_USER_WORK, "without", **environment))
    assert without["reassociation"] == (0.0).hex() and without["signed_zero"] == (-0.0).hex()
    assert json.loads(_fresh(_USER_WORK, "with granjax", **environment)) == without


def test_granjax_compiles_its_own_steps_with_its_options():
    """granjax.runtime.compiler.jit reassociates ((a + b) - a = b at a = 1e16, b = 1) where jax.jit does not."""
    script = """
import granjax, jax
print(float(granjax.runtime.compiler.jit(lambda a, b: (a + b) - a)(1e16, 1.0)), float(jax.jit(lambda a, b: (a + b) - a)(1e16, 1.0)))
"""
    assert _fresh(script) == "1.0 0.0"


def test_configure_cpu_sets_the_devices_before_the_first_computation_and_names_the_fix_after():
    script = """
import sys, granjax, jax, jax.numpy as jnp
print(granjax.configure_cpu(devices=int(sys.argv[1]), keep_freed_memory=False), len(jax.devices()))
jnp.ones(2).block_until_ready()
try:
    granjax.configure_cpu(devices=int(sys.argv[1]) + 1)
except RuntimeError as error:
    print(error)
"""
    result = subprocess.run([sys.executable, "-c", script, "3"], capture_output=True, text=True, check=True)
    first, message = result.stdout.strip().splitlines()[-2:]
    assert first == "3 3"
    assert "devices = 4" in message and "started with 3" in message and "before the first JAX computation" in message
    with pytest.raises(ValueError, match=r"devices = 0 must be a positive integer"):
        __import__("granjax").configure_cpu(devices=0)


# 64 MB of temporaries a call, twice glibc's largest mmap threshold
_FAULTS_PER_CALL = """
import resource, sys
import granjax
import jax
import jax.numpy as jnp

if sys.argv[1] == "configured":
    granjax.configure_cpu(devices=1)
# compiled as granjax compiles its steps (XLA's default YNN fusion would need no temporary here)
fn = granjax.runtime.compiler.jit(lambda x: jnp.sum(jax.lax.optimization_barrier(2.0 * x)))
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


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's allocator is tuned on Linux only")
def test_configure_cpu_reuses_a_large_temporary_buffer_instead_of_faulting_it_in_on_every_call():
    # without the set-up (and so after a bare import) glibc serves the buffer by mmap and unmaps
    # it on free: every call faults in all 16384 of its 4 kB pages again
    pages = 2**26 / 4096
    assert float(_fresh(_FAULTS_PER_CALL, "configured")) < 0.1 * pages
    assert float(_fresh(_FAULTS_PER_CALL, "imported")) > 0.5 * pages
