"""Analysis of runs: observables of a state or a run (``observables``), the recorded time series
(``records``) and the spatial structure of a gas (``structure``: clusters, density and shear
modes, the cooling regime). The submodules load on first use.
"""

from granjax._lazy import lazy_attributes

__all__ = ["observables", "records", "structure"]

__getattr__, __dir__ = lazy_attributes(__name__, {}, set(__all__))
