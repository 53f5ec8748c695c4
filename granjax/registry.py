"""The long-range methods a scene may name, and the class that implements each.

Kept free of JAX (the command line validates scenes before it imports anything heavy): each
entry is ``"module:class"`` of a :class:`granjax.forces.term.LongRangeTerm` subclass. A new
method is one new module and one line here.
"""

import importlib

LONG_RANGE_METHODS = {
    "direct": "granjax.forces.direct:DirectTerm",
    "pme": "granjax.forces.pme:PMETerm",
    "hlc": "granjax.forces.hlc:HLCTerm",
    "p3m": "granjax.forces.p3m:P3MTerm",
}


def long_range_class(method):
    """The :class:`~granjax.forces.term.LongRangeTerm` subclass registered as ``method``."""
    if method not in LONG_RANGE_METHODS:
        raise ValueError(f"long_range.method = {method!r} is not a registered method; allowed: "
                         f"{sorted(LONG_RANGE_METHODS)}")
    module, name = LONG_RANGE_METHODS[method].split(":")
    return getattr(importlib.import_module(module), name)
