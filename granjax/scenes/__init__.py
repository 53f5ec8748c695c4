"""Scenes: the validated description of a run (``scene``) and its TOML files (``files``: a file
read, the embedded default). The TOML files shipped with granjax lie beside these modules
(``demo.toml``, ``ring.toml``). The names below load on first use.
"""

from granjax._lazy import lazy_attributes

_NAMES = {
    "Scene": "granjax.scenes.scene",
    "demo_scene": "granjax.scenes.files",
    "load_scene": "granjax.scenes.files",
}
_SUBMODULES = {"files", "scene"}

__all__ = sorted(_NAMES)

__getattr__, __dir__ = lazy_attributes(__name__, _NAMES, _SUBMODULES)
