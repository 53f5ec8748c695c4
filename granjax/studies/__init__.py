"""Studies built on many runs: elastic equilibrium sweeps over strength and temperature
(``sweep``), optax fits of the thesis's correction factors to their g(2a) ratios (``fitting``),
and a Metropolis sampler of the same equilibrium without molecular dynamics (``montecarlo``).
The submodules load on first use.
"""

from granjax._lazy import lazy_attributes

__all__ = ["fitting", "montecarlo", "sweep"]

__getattr__, __dir__ = lazy_attributes(__name__, {}, set(__all__))
