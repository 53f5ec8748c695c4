"""Scene files: a TOML scene read and validated, and the embedded default scene.

Free of JAX, like :mod:`granjax.scenes.scene`: the command line checks a file before anything
heavy loads.
"""

import tomllib
from importlib import resources

from granjax._validation import require_toml
from granjax.rings.scene import scene_from_ring_file
from granjax.scenes.scene import Scene


def load_scene(path):
    """The :class:`~granjax.scenes.scene.Scene` of a TOML scene file; flat ``[ring]`` + ``[run]``
    files of earlier versions load as their ring scene (:func:`granjax.rings.load_ring`)."""
    data = require_toml(path)
    name = str(path).rsplit("/", 1)[-1].removesuffix(".toml")
    if "ring" in data and "particles" not in data:
        return scene_from_ring_file(data, name=name)
    return Scene.from_dict(data, name=name)


def demo_scene():
    """The embedded default: thesis homogeneous cooling, N = 1000, nu = 0.076, r = 0.9 (ch 4)."""
    text = resources.files("granjax").joinpath("scenes/demo.toml").read_text()
    return Scene.from_dict(tomllib.loads(text), name="demo")


__all__ = ["demo_scene", "load_scene"]
