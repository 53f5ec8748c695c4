import jax

# Two host devices so that sharded code paths are testable on CPU (diffrax/equinox habit).
jax.config.update("jax_num_cpu_devices", 2)
jax.config.update("jax_enable_x64", True)

import granjax  # noqa: E402,F401  (enables x64 the same way users get it)
