import os
import pathlib
import tempfile

import jax

# Two host devices so that sharded code paths are testable on CPU (diffrax/equinox habit).
jax.config.update("jax_num_cpu_devices", 2)
jax.config.update("jax_enable_x64", True)

import granjax  # noqa: E402,F401  (enables x64 the same way users get it)
from granjax import compilation_cache  # noqa: E402

# Tests build the same jitted blocks many times over; one cache per xdist worker (JAX writes
# entries non-atomically, so two processes must not share a directory); the CLI subprocesses a
# worker starts (and waits for) inherit its directory through the environment.
os.environ[compilation_cache.ENVIRONMENT] = str(
    pathlib.Path(tempfile.gettempdir()) / f"granjax-test-xla-{os.getuid()}" / os.environ.get("PYTEST_XDIST_WORKER", "main"))
compilation_cache.enable()
