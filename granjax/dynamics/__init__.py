"""Time integration: the velocity-Verlet step with multiple time stepping (``integrator``), the
jitted block loop with its records, checks and progress (``simulation``) and the time-step
advice from the contact time and the long-range forces (``timestep``). The submodules load on
first use.
"""

from granjax._lazy import lazy_attributes

__all__ = ["integrator", "simulation", "timestep"]

__getattr__, __dir__ = lazy_attributes(__name__, {}, set(__all__))
