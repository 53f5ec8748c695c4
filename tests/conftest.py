import gc
import os

import jax
import pytest

# Two host devices so that sharded code paths are testable on CPU (diffrax/equinox habit).
jax.config.update("jax_num_cpu_devices", 2)
jax.config.update("jax_enable_x64", True)

import granjax  # noqa: E402,F401  (enables x64 the same way users get it)
from granjax.runtime import compilation_cache  # noqa: E402

# No persistent compilation cache in the suite, for the workers and the CLI subprocesses they
# start (through the environment): its writes map memory too (a worker segfaulted once inside
# executable.serialize() with the mappings exhausted, see below).
os.environ[compilation_cache.ENVIRONMENT] = "off"


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Free every compiled program after each test module. XLA's CPU executables keep their
    machine code in memory mappings of their own: a worker that compiled a few hundred programs
    held ~14 000 mappings after three minutes, and past the kernel's vm.max_map_count (65 530
    by default) the next compilation aborts or segfaults inside XLA, in whichever test is
    running (four fresh-clone CI runs lost a worker so, in a different test each time)."""
    yield
    jax.clear_caches()
    gc.collect()
