"""Ring-shaped particle systems around a central body (thesis ch. 5): set-up and observables."""

from granjax.rings.observables import (
    azimuthal_velocity,
    cylindrical,
    kepler_dispersion,
    moonlets,
    optical_depth,
    radial_moments,
    ring_temperature,
    virial_ratio,
)
from granjax.rings.setup import (
    RingRun,
    RingScene,
    load_ring,
    prepare_ring,
    ring_summary,
    run_ring,
    thesis_ring,
)

__all__ = [
    "RingRun",
    "RingScene",
    "azimuthal_velocity",
    "cylindrical",
    "kepler_dispersion",
    "load_ring",
    "moonlets",
    "optical_depth",
    "prepare_ring",
    "radial_moments",
    "ring_summary",
    "ring_temperature",
    "run_ring",
    "thesis_ring",
    "virial_ratio",
]
