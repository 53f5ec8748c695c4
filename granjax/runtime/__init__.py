"""How granjax runs on a machine: per-function XLA options (``compiler``), the explicit process
set-up and the machine line (``host``), the persistent compilation cache, memory estimates
checked before a run (``memory``) and ensemble members spread over devices (``sharding``).
The submodules load on first use.
"""

from granjax._lazy import lazy_attributes

__all__ = ["compilation_cache", "compiler", "host", "memory", "sharding"]

__getattr__, __dir__ = lazy_attributes(__name__, {}, set(__all__))
