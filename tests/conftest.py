import os

import jax

# Two host devices so that sharded code paths are testable on CPU (diffrax/equinox habit).
jax.config.update("jax_num_cpu_devices", 2)
jax.config.update("jax_enable_x64", True)

import granjax  # noqa: E402,F401  (enables x64 the same way users get it)
from granjax import compilation_cache  # noqa: E402

# No persistent compilation cache in the suite, for the workers and the CLI subprocesses they
# start (through the environment): in fresh-clone runs a worker segfaulted inside JAX's cache
# write (jax._src.compilation_cache.put_executable_and_time, in executable.serialize()), in a
# different test each time; the suite takes ~2x longer without it.
os.environ[compilation_cache.ENVIRONMENT] = "off"
