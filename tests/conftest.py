import os

import jax

# Two host devices so that sharded code paths are testable on CPU (diffrax/equinox habit).
jax.config.update("jax_num_cpu_devices", 2)
jax.config.update("jax_enable_x64", True)

import granjax  # noqa: E402,F401  (enables x64 the same way users get it)
from granjax import compilation_cache  # noqa: E402

# No persistent compilation cache in the suite: in three fresh-clone runs a worker died inside
# JAX's cache write (_compile_and_write_cache: an abort, then segfaults) in different tests;
# the CLI subprocesses inherit the setting through the environment.
os.environ[compilation_cache.ENVIRONMENT] = "off"
