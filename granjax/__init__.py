"""granjax: dilute granular gases with dissipative contacts and long-range 1/r forces.

Importing granjax turns on ``jax_enable_x64``: contact overlaps are ~1e-3 of a radius and
float32 positions would round them away. Pass float32 arrays explicitly to measure float32.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from granjax import contact, forces, initial, multipole, observables, theory  # noqa: E402
from granjax.boundary import Boundary  # noqa: E402
from granjax.contact import SpringDashpot  # noqa: E402
from granjax.runner import run  # noqa: E402
from granjax.scene import Scene, demo_scene, load_scene  # noqa: E402
from granjax.simulation import Records  # noqa: E402
from granjax.state import ParticleState  # noqa: E402
from granjax.timestep import advise_time_step  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "Boundary",
    "ParticleState",
    "Records",
    "Scene",
    "SpringDashpot",
    "advise_time_step",
    "contact",
    "demo_scene",
    "forces",
    "initial",
    "load_scene",
    "multipole",
    "observables",
    "run",
    "theory",
    "__version__",
]
