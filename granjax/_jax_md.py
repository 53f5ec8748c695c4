"""The jax-md modules granjax uses, without the cost of jax-md's package import.

``jax_md/__init__.py`` executes every submodule: ``rigid_body`` builds its shape library with
jax at import (3.7 s on a 2-core CPU) and ``nn`` pulls in e3nn, flax and sympy (1.8 s), about
5 s before any work, against 0.04 s for what granjax needs (``space``, ``partition``,
``dataclasses`` and the PME reciprocal sum). When jax-md is not imported yet, the package is
set up here with those heavy submodules registered as lazy modules
(:class:`importlib.util.LazyLoader`): each is executed on its first attribute access, so
``import jax_md; jax_md.rigid_body.monomer`` still works for a user, only later.
"""

import importlib.machinery
import importlib.util
import sys

# submodules of jax_md/__init__.py that granjax never touches (colab_tools is imported there
# inside try/except, and is deferred the same way)
_DEFERRED = ("energy", "minimize", "simulate", "elasticity", "nn", "interpolate", "rigid_body", "colab_tools")


def _import_package():
    if "jax_md" in sys.modules:
        return
    spec = importlib.util.find_spec("jax_md")  # top level: finds without executing
    package = importlib.util.module_from_spec(spec)
    sys.modules["jax_md"] = package
    try:
        for name in _DEFERRED:
            sub = importlib.machinery.PathFinder.find_spec(f"jax_md.{name}", spec.submodule_search_locations)
            if sub is None:
                continue
            sub.loader = importlib.util.LazyLoader(sub.loader)
            module = importlib.util.module_from_spec(sub)
            sys.modules[sub.name] = module
            sub.loader.exec_module(module)
            # bound before __init__ runs, so its "from jax_md import nn" finds the attribute and
            # never asks the lazy module for __spec__ (which would load it)
            setattr(package, name, module)
        spec.loader.exec_module(package)
    except BaseException:
        for name in [m for m in sys.modules if m == "jax_md" or m.startswith("jax_md.")]:
            del sys.modules[name]
        raise


_import_package()

from jax_md import dataclasses, partition, space  # noqa: E402
from jax_md._energy import electrostatics  # noqa: E402

__all__ = ["dataclasses", "electrostatics", "partition", "space"]
