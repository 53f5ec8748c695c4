"""Initial conditions: non-overlapping positions and Maxwellian velocities, reproducible from a key."""

import math

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import require_in_range
from granjax.neighbors import ContactSearch
from granjax.observables import granular_temperature, momentum

RANDOM_CLOSE_PACKING = 0.64


def box_side(number, radius, volume_fraction):
    """Edge [m] of the cube holding ``number`` spheres of ``radius`` at ``volume_fraction``."""
    require_in_range("volume_fraction", volume_fraction, 0.0, RANDOM_CLOSE_PACKING, low_open=True, high_open=True)
    return (number * 4.0 / 3.0 * math.pi * radius**3 / volume_fraction) ** (1.0 / 3.0)


def volume_fraction(radius, boundary):
    """Volume fraction nu = sum_i (4/3) pi a_i^3 / V of the boundary's box."""
    return float(np.sum(4.0 / 3.0 * np.pi * np.asarray(radius) ** 3) / boundary.volume)


def random_gas(key, radius, boundary, *, max_sweeps=2000):
    """Uniformly random positions [N, 3] with no two spheres overlapping.

    All centres are drawn uniformly (inside [a, L - a] for walls); then, sweep after sweep, one
    sphere of every overlapping pair is drawn again, until no overlap is left. The result is the
    uniform distribution conditioned on no overlap, without the pile-up of exactly touching
    pairs that pushing overlaps apart would leave (those would all collide at t = 0). Each sweep
    is O(N) through the cell list, so N = 1e5 takes seconds at the thesis's densities; above
    nu ~ 0.35 redrawing stalls and the lattices are the way to go.
    """
    radius = jnp.asarray(radius, dtype=float)
    nu = volume_fraction(radius, boundary)
    require_in_range("volume_fraction", nu, 0.0, RANDOM_CLOSE_PACKING, low_open=True, high_open=True)
    n = radius.shape[0]
    box = boundary.box_array
    low = radius[:, None] if boundary.kind == "walls" else jnp.zeros((n, 1))
    high = box - radius[:, None] if boundary.kind == "walls" else jnp.broadcast_to(box, (n, 3))

    def draw(key):
        return low + jax.random.uniform(key, (n, 3), dtype=float) * (high - low)

    diameter = 2.0 * float(jnp.max(radius))
    search = ContactSearch(boundary, cutoff=diameter, skin=0.25 * diameter)
    displacement = jax.vmap(boundary.displacement_fn())

    @jax.jit
    def sweep(key, position, neighbors):
        neighbors = search.rebuild(position, neighbors)
        i, j = search.pairs(neighbors)
        valid = (i < n) & (j < n)
        i, j = jnp.where(valid, i, 0), jnp.where(valid, j, 0)
        distance = jnp.linalg.norm(displacement(position[i], position[j]), axis=1)
        overlapping = valid & (distance < radius[i] + radius[j])
        redraw = jax.ops.segment_max(overlapping.astype(jnp.int32), jnp.maximum(i, j), n) > 0
        return jnp.where(redraw[:, None], draw(key), position), neighbors, jnp.sum(overlapping)

    key, first = jax.random.split(key)
    position = draw(first)
    neighbors = search.allocate(position)
    for _ in range(max_sweeps):
        key, subkey = jax.random.split(key)
        candidate, neighbors, overlaps = sweep(subkey, position, neighbors)
        if search.overflowed(neighbors):
            neighbors = search.allocate(position, extra_capacity=2)
            continue
        if int(overlaps) == 0:
            return position
        position = candidate
    raise RuntimeError(
        f"random_gas: overlaps remain after {max_sweeps} sweeps at volume_fraction = {nu:.3f}; "
        "use placement 'cubic' or 'hcp' for dense packings"
    )


def cubic_lattice(number, radius, boundary):
    """The first ``number`` sites of a simple cubic lattice filling the box, cell-centred [N, 3]."""
    per_side = math.ceil(number ** (1.0 / 3.0) - 1e-9)
    spacing = np.asarray(boundary.box) / per_side
    _require_spacing("cubic lattice", float(np.min(spacing)), radius)
    grid = np.stack(np.meshgrid(*[np.arange(per_side)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    return jnp.asarray((grid[:number] + 0.5) * spacing)


def hcp_lattice(number, radius, boundary):
    """The first ``number`` sites of a hexagonal close-packed lattice in the box [N, 3].

    The nearest-neighbour distance is the largest (within 0.5 %) that fits ``number`` sites.
    """
    box = np.asarray(boundary.box)
    spacing = (math.sqrt(2.0) * np.prod(box) / number) ** (1.0 / 3.0)
    while True:
        sites = _hcp_sites(spacing, box)
        if len(sites) >= number:
            break
        spacing *= 0.995
    _require_spacing("hcp lattice", spacing, radius)
    return jnp.asarray(sites[:number])


def _hcp_sites(spacing, box):
    row = spacing * math.sqrt(3.0) / 2.0
    layer = spacing * math.sqrt(2.0 / 3.0)
    sites = []
    for k in range(int(box[2] // layer)):
        for j in range(int(box[1] // row)):
            for i in range(int(box[0] // spacing)):
                x = (i + 0.5 * (j % 2) + 0.5 * (k % 2)) * spacing
                y = (j + (k % 2) / 3.0) * row
                if x + 0.5 * spacing <= box[0] + 1e-12:
                    sites.append((x + 0.25 * spacing, y + 0.25 * row, (k + 0.5) * layer))
    return np.asarray(sites).reshape(-1, 3)


def _require_spacing(name, spacing, radius):
    diameter = 2.0 * float(np.max(radius))
    if spacing < diameter:
        raise ValueError(f"{name}: site spacing {spacing:g} m is below the particle diameter {diameter:g} m; "
                         "lower the number of particles or the radius")


def maxwellian_velocities(key, mass, temperature):
    """Gaussian velocities [N, 3] with zero total momentum and exactly the granular temperature.

    ``temperature`` is T_g [m^2/s^2] of eq 4.2; each particle's velocity variance is scaled by
    <m>/m_i (equipartition), then the mean flow is removed and the set rescaled.
    """
    require_in_range("temperature", temperature, 0.0)
    mass = jnp.asarray(mass, dtype=float)
    velocity = jax.random.normal(key, (mass.shape[0], 3), dtype=float) * jnp.sqrt(jnp.mean(mass) / mass)[:, None]
    velocity = velocity - momentum(velocity, mass) / jnp.sum(mass)
    return velocity * jnp.sqrt(temperature / granular_temperature(velocity, mass))


def placement(kind, key, radius, boundary):
    """Positions by name: "random", "cubic" or "hcp"."""
    n = len(np.atleast_1d(radius))
    if kind == "random":
        return random_gas(key, radius, boundary)
    if kind == "cubic":
        return cubic_lattice(n, radius, boundary)
    if kind == "hcp":
        return hcp_lattice(n, radius, boundary)
    raise ValueError(f"placement = {kind!r} is not allowed; choose one of ['cubic', 'hcp', 'random']")


__all__ = [
    "box_side",
    "cubic_lattice",
    "hcp_lattice",
    "maxwellian_velocities",
    "placement",
    "random_gas",
    "volume_fraction",
]
