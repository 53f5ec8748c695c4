"""Observables of a ring around a central body (thesis sec 5.1): temperatures, virial ratio, tau(R).

All positions are taken relative to the central body, ``R`` is the distance in its equatorial
(x, y) plane and the azimuth points along the mean rotation (+z).
"""

import numpy as np

from granjax.analysis.structure import clusters


def cylindrical(position, velocity, centre):
    """(R [N], v_R [N], v_phi [N], v_z [N]) about the axis through ``centre`` along z."""
    offset = np.asarray(position, float) - np.asarray(centre, float)
    velocity = np.asarray(velocity, float)
    radius = np.hypot(offset[..., 0], offset[..., 1])
    cos, sin = offset[..., 0] / radius, offset[..., 1] / radius
    v_radial = velocity[..., 0] * cos + velocity[..., 1] * sin
    v_azimuthal = -velocity[..., 0] * sin + velocity[..., 1] * cos
    return radius, v_radial, v_azimuthal, velocity[..., 2]


def ring_temperature(velocity):
    """T_g of eq 5.2 [m^2/s^2]: (<v^2> - <|v|>^2)/3, the thesis's ring temperature.

    The squared mean speed replaces the squared mean velocity so that opposite sides of the ring
    do not cancel. It still counts the Kepler shear across the ring's width as "temperature":
    a cold ring of width w has T_g ~ (v_K w / (2 R_0))^2 / 3 (see :func:`kepler_dispersion`).
    """
    velocity = np.asarray(velocity, float)
    speed = np.linalg.norm(velocity, axis=-1)
    return (np.mean(speed**2, axis=-1) - np.mean(speed, axis=-1) ** 2) / 3.0


def kepler_dispersion(position, velocity, central):
    """Velocity dispersion about the local Kepler flow [m^2/s^2]: <|v - v_K(R) e_phi|^2>/3.

    This is the random motion a collision sees (the shear of the circular orbits removed), so it
    is the temperature that kinetic theory and the viscosity of eq 5.6 mean; eq 5.2 mixes into it
    the systematic velocity difference between inner and outer orbits.
    """
    radius, v_radial, v_azimuthal, v_vertical = cylindrical(position, velocity, central.centre)
    relative = v_azimuthal - central.kepler_speed(radius)
    return np.mean(v_radial**2 + relative**2 + v_vertical**2, axis=-1) / 3.0


def virial_ratio(kinetic_energy, potential_energy):
    """-<E_kin>_t / <E_pot>_t (eq 5.4; 0.5 for bound 1/r orbits), averaged over the given times."""
    return -np.mean(kinetic_energy, axis=-1) / np.mean(potential_energy, axis=-1)


def optical_depth(position, radius, central, edges):
    """tau(R) of eq 5.5 in annuli ``edges`` [m]: sum of pi a_i^2 over the annulus area."""
    distance = cylindrical(position, np.zeros_like(np.asarray(position, float)), central.centre)[0]
    area = np.histogram(distance, bins=edges, weights=np.pi * np.broadcast_to(radius, distance.shape) ** 2)[0]
    return area / (np.pi * np.diff(np.asarray(edges, float) ** 2))


def radial_moments(position, central, mass=None):
    """(mu1 [m], mu2 [m^2], variance [m^2]) of the radial distribution (eqs 5.21-5.24).

    f(R) of eq 5.21 is the (mass-weighted) distribution of the particles' R, so the moments are
    sample means: mu^(i) = <R^i>, V = mu2 - mu1^2.
    """
    distance = cylindrical(position, np.zeros_like(np.asarray(position, float)), central.centre)[0]
    weight = np.ones_like(distance) if mass is None else np.broadcast_to(mass, distance.shape)
    mu1 = np.sum(weight * distance) / np.sum(weight)
    mu2 = np.sum(weight * distance**2) / np.sum(weight)
    return mu1, mu2, mu2 - mu1**2


def azimuthal_velocity(position, velocity, central, edges):
    """(mean v_phi [m/s], particle count) in annuli ``edges`` [m], to set beside eq 5.1 (Fig 5.1)."""
    distance, _, v_azimuthal, _ = cylindrical(position, velocity, central.centre)
    counts = np.histogram(distance, bins=edges)[0]
    sums = np.histogram(distance, bins=edges, weights=v_azimuthal)[0]
    return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan), counts


def moonlets(position, radius, *, linking=2.05, minimum=2):
    """Sizes of the clusters of touching grains (friends of friends at ``linking`` a), largest first.

    Only clusters of at least ``minimum`` particles are returned (the moonlets of Fig 5.15).
    """
    radius = float(np.max(radius))
    _, sizes = clusters(position, np.ones(3), linking * radius, periodic=False)
    return sizes[sizes >= minimum]


__all__ = [
    "azimuthal_velocity",
    "cylindrical",
    "kepler_dispersion",
    "moonlets",
    "optical_depth",
    "radial_moments",
    "ring_temperature",
    "virial_ratio",
]
