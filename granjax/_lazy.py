"""Package attributes that import their module on first use (PEP 562)."""

import importlib


def lazy_attributes(package, names, submodules=()):
    """(__getattr__, __dir__) for ``package``: ``names`` maps an attribute to the module that
    defines it, ``submodules`` are imported as ``package.name``. A loaded attribute is cached in
    the package's namespace, so each import happens once."""
    namespace = importlib.import_module(package).__dict__

    def __getattr__(name):
        if name in submodules:
            return importlib.import_module(f"{package}.{name}")
        if name in names:
            value = getattr(importlib.import_module(names[name]), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(namespace) | set(names) | set(submodules))

    return __getattr__, __dir__
