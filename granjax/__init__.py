"""granjax: dilute granular gases with dissipative contacts and long-range 1/r forces.

Importing granjax turns on ``jax_enable_x64``, the one global setting it changes: contact
overlaps are ~1e-3 of a radius and float32 positions would round them away. In a JAX already
imported it is set with ``jax.config``; otherwise through ``JAX_ENABLE_X64=True`` in the
environment, which JAX reads when it is imported and child processes inherit. Pass float32
arrays explicitly to measure float32.

Nothing else global changes on import: ``XLA_FLAGS``, ``jax.devices()`` and the allocator are
as they were, and a user's own ``jax.jit`` compiles as without granjax. granjax compiles its
own steps with fast XLA options passed per function (:mod:`granjax.runtime.compiler`); the process-wide
CPU set-up (one JAX device per core for ensembles, an allocator that keeps freed memory) is one
explicit call, :func:`granjax.configure_cpu`, which the command line makes.

The names below load on first use (PEP 562), so ``import granjax`` and the command line's
scene validation cost no JAX import; ``granjax.run`` and the rest import what they need.
"""

import os
import sys

from granjax._lazy import lazy_attributes

if "jax" in sys.modules:
    sys.modules["jax"].config.update("jax_enable_x64", True)
else:
    # read by JAX when it is first imported (by granjax or the user), before any array exists
    os.environ["JAX_ENABLE_X64"] = "True"

__version__ = "0.1.0"

_SUBMODULES = {"analysis", "contact", "dynamics", "forces", "initial", "io", "rings", "runtime", "scenes", "studies", "theory"}
_NAMES = {
    "Boundary": "granjax.boundary",
    "ParticleState": "granjax.state",
    "Records": "granjax.analysis.records",
    "Scene": "granjax.scenes.scene",
    "SpringDashpot": "granjax.contact.spring_dashpot",
    "advise_time_step": "granjax.dynamics.timestep",
    "configure_cpu": "granjax.runtime.host",
    "demo_scene": "granjax.scenes.files",
    "load_scene": "granjax.scenes.files",
    "run": "granjax.runner",
}

__all__ = sorted(_SUBMODULES | set(_NAMES)) + ["__version__"]


__getattr__, __dir__ = lazy_attributes(__name__, _NAMES, _SUBMODULES)
