"""Ring-shaped particle systems around a central body (thesis ch. 5): set-up and observables.

Names load on first use, so :func:`load_ring` validates a ring file without importing JAX.
"""

from granjax._lazy import lazy_attributes

_NAMES = {
    "RingScene": "granjax.rings.scene",
    "load_ring": "granjax.rings.scene",
    "thesis_ring": "granjax.rings.scene",
    "RingRun": "granjax.rings.setup",
    "prepare_ring": "granjax.rings.setup",
    "ring_summary": "granjax.rings.setup",
    "run_ring": "granjax.rings.setup",
    "azimuthal_velocity": "granjax.rings.observables",
    "cylindrical": "granjax.rings.observables",
    "kepler_dispersion": "granjax.rings.observables",
    "moonlets": "granjax.rings.observables",
    "optical_depth": "granjax.rings.observables",
    "radial_moments": "granjax.rings.observables",
    "ring_temperature": "granjax.rings.observables",
    "virial_ratio": "granjax.rings.observables",
}

__all__ = sorted(_NAMES)


__getattr__, __dir__ = lazy_attributes(__name__, _NAMES)
