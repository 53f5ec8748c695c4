"""Initial conditions: non-overlapping positions and Maxwellian velocities, reproducible from a key."""

import math

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import require_in_range
from granjax.analysis.observables import granular_temperature, momentum
from granjax.forces.cells import cell_index, cell_table, flat_cell_id
from granjax.runtime import compiler

RANDOM_CLOSE_PACKING = 0.64
ALL_PAIRS_BELOW = 1024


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

    return without_overlaps(key, draw, radius, boundary, max_sweeps=max_sweeps)


def without_overlaps(key, draw, radius, boundary, *, max_sweeps=2000, partner=None):
    """Positions from ``draw(key) -> [N, 3]``, conditioned on no two spheres overlapping.

    Sweep after sweep, one sphere of every overlapping pair takes its position from a fresh draw
    (see :func:`random_gas`); raises RuntimeError if overlaps remain after ``max_sweeps``.
    ``partner`` [N] (indices) ties spheres whose draws are made together: one is redrawn with
    the other, so a symmetry that ``draw`` builds in survives.
    Up to ``ALL_PAIRS_BELOW`` spheres every pair is checked, above through cells a diameter
    wide (:func:`_cell_overlaps`); the sweeps run in one compiled loop.
    """
    n = radius.shape[0]
    diameter = 2.0 * float(jnp.max(radius))
    overlapping_pairs = (_all_pairs_overlaps if n < ALL_PAIRS_BELOW else _cell_overlaps)(radius, boundary, diameter)

    def sweep(carry, capacity):
        key, position, _, done, _ = carry
        advanced, subkey = jax.random.split(key)
        redraw, overlaps, fullest = overlapping_pairs(position, capacity)
        if partner is not None:
            redraw = redraw | redraw[partner]
        # a full cell may hide overlaps: undo the sweep (key, positions, count), grow the cells
        # and sweep again, so that the positions never depend on the capacity
        fits = fullest <= capacity
        return (jnp.where(fits, advanced, key), jnp.where((redraw & fits)[:, None], draw(subkey), position), overlaps,
                done + fits.astype(jnp.int32), fullest)

    def sweeps(carry, capacity):
        """Sweeps in one compiled loop until no overlap is left, a cell of ``capacity`` slots
        overflows or ``max_sweeps`` are spent (each sweep: one pass over the cells, one redraw)."""
        def unfinished(carry):
            _, _, overlaps, done, fullest = carry
            return (overlaps != 0) & (done < max_sweeps) & (fullest <= capacity)

        return jax.lax.while_loop(unfinished, lambda carry: sweep(carry, capacity), carry)

    sweeps = compiler.jit(sweeps, static_argnums=1)
    key, first = jax.random.split(key)
    capacity = 8  # slots per cell of one diameter: ~0.15 spheres on average at nu = 0.076, 0.7 at 0.35
    carry = (key, draw(first), jnp.asarray(-1, jnp.int32), jnp.asarray(0, jnp.int32), jnp.asarray(0, jnp.int32))
    while True:
        key, position, overlaps, done, fullest = sweeps(carry, capacity)
        overflowed = int(fullest) > capacity
        if int(overlaps) == 0 and not overflowed:
            return position
        if int(done) >= max_sweeps:
            break
        capacity = 2 * int(fullest) if overflowed else capacity
        carry = (key, position, overlaps, done, jnp.asarray(0, jnp.int32))
    raise RuntimeError(
        f"overlaps remain after {max_sweeps} sweeps of redrawing at volume fraction "
        f"{volume_fraction(radius, boundary):.3f} of the box; use placement 'cubic' or 'hcp' for dense packings, "
        "or a wider ring"
    )


def _all_pairs_overlaps(radius, boundary, diameter):
    """``overlaps(position, capacity) -> (redraw [N], overlapping pairs, 0)``, every pair
    checked: cheaper than a cell grid over a box that is mostly empty, as a ring's is."""
    n = radius.shape[0]
    displacement = boundary.displacement_fn()
    i, j = np.triu_indices(n, 1)

    def overlaps(position, capacity):
        distance = jnp.linalg.norm(displacement(position[i], position[j]), axis=1)
        overlapping = distance < radius[i] + radius[j]
        redraw = jax.ops.segment_max(overlapping.astype(jnp.int32), jnp.asarray(j), n) > 0
        return redraw, jnp.sum(overlapping, dtype=jnp.int32), jnp.asarray(0, jnp.int32)

    return overlaps


def _cell_overlaps(radius, boundary, diameter):
    """``overlaps(position, capacity) -> (redraw [N], overlapping pairs, fullest cell)``: the
    spheres that overlap one of lower index, found through cells at least a diameter wide
    (``capacity`` slots each; the fullest cell's count says when that was too few). One sort of
    the cell ids a sweep: a jax-md list rebuild cost ~20-90 ms at N = 1e4, this ~5x less."""
    n = radius.shape[0]
    box = np.asarray(boundary.box, dtype=float)
    cells = np.maximum(1, np.floor(box / diameter)).astype(int)
    width = box / cells
    stencil = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    displacement = boundary.displacement_fn()
    periodic = boundary.kind == "periodic"
    index = jnp.arange(n)

    def overlaps(position, capacity):
        cell = cell_index(position, width, tuple(cells))
        table, fullest = cell_table(flat_cell_id(cell, cells), int(np.prod(cells)), capacity)
        around = cell[:, None, :] + stencil[None]  # [N, 27, 3]
        inside = jnp.ones(around.shape[:2], bool)
        if periodic:
            around = around % cells
        else:
            inside = jnp.all((around >= 0) & (around < cells), axis=-1)
            around = jnp.clip(around, 0, cells - 1)
        others = jnp.where(inside[..., None], table[flat_cell_id(around, cells)], n).reshape(n, -1)
        lower = others < index[:, None]  # each pair once, the higher index redrawn (padding n never lower)
        partner = jnp.where(lower, others, 0)
        distance = jnp.linalg.norm(displacement(position[:, None, :], position[partner]), axis=-1)
        overlapping = lower & (distance < radius[:, None] + radius[partner])
        return jnp.any(overlapping, axis=1), jnp.sum(overlapping, dtype=jnp.int32), fullest.astype(jnp.int32)

    return overlaps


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


def keplerian_ring(key, radius, central, boundary, *, ring_radius, width, thickness, dispersion,
                   profile=None):
    """A thin ring on circular Kepler orbits (eq 5.1) around ``central``: (positions, velocities) [N, 3].

    Radii R are drawn from the optical-depth profile tau(R) (eq 5.5: the probability of R is
    ~ R tau(R)): a Gaussian of standard deviation ``width`` about ``ring_radius`` by default, or
    ``profile = (R_grid, tau_grid)`` tabulated data. Azimuths are uniform, heights z Gaussian
    with standard deviation ``thickness`` about the body's plane, cut at 3 standard deviations
    (so that a thin box holds them); overlaps are redrawn. Each
    particle gets the Kepler velocity sqrt(G M_c / R) along the azimuth plus an isotropic
    Gaussian ``dispersion`` [m/s] per component. Particles are drawn in mirror pairs, (R, phi, z)
    and (R, phi + pi, -z), so that the ring's centre of mass sits on the body (the thesis's
    advice of ch. 7) without translating the ring, which for N ~ (R_0/width)^2 would move every
    particle off its circle by as much as the ring is wide; for odd N the one unpaired particle
    leaves an offset of R_0/N. The total momentum of the drawn orbits is ~v_K/sqrt(N) x mass
    and is left as drawn: the fixed body does not conserve it.
    """
    require_in_range("ring_radius", ring_radius, central.radius, low_open=True)
    require_in_range("width", width, 0.0, low_open=True)
    require_in_range("thickness", thickness, 0.0)
    require_in_range("dispersion", dispersion, 0.0)
    radius = jnp.asarray(radius, dtype=float)
    n = radius.shape[0]
    if profile is None:
        grid = np.linspace(max(central.radius, ring_radius - 6.0 * width), ring_radius + 6.0 * width, 4001)
        tau = np.exp(-0.5 * ((grid - ring_radius) / width) ** 2)
    else:
        grid, tau = (np.asarray(x, dtype=float) for x in profile)
        require_in_range("profile radii", grid, central.radius, low_open=True)
        require_in_range("profile optical depth", tau, 0.0)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (grid[1:] * tau[1:] + grid[:-1] * tau[:-1]) * np.diff(grid))])
    cdf = jnp.asarray(cdf / cdf[-1])
    grid = jnp.asarray(grid)
    centre = jnp.asarray(central.centre)
    mirrored, drawn = n // 2, n - n // 2
    partner = np.arange(n)
    partner[:mirrored], partner[drawn:] = np.arange(drawn, n), np.arange(mirrored)

    def draw(key):
        radial, azimuthal, vertical = jax.random.split(key, 3)
        distance = jnp.interp(jax.random.uniform(radial, (drawn,)), cdf, grid)
        angle = jax.random.uniform(azimuthal, (drawn,), maxval=2.0 * jnp.pi)
        height = thickness * jax.random.truncated_normal(vertical, -3.0, 3.0, (drawn,))
        offset = jnp.stack([distance * jnp.cos(angle), distance * jnp.sin(angle), height], axis=1)
        return centre + jnp.concatenate([offset, -offset[:mirrored]])

    position_key, velocity_key = jax.random.split(key)
    position = without_overlaps(position_key, draw, radius, boundary, partner=jnp.asarray(partner))
    offset = position - centre
    planar = jnp.linalg.norm(offset[:, :2], axis=1)
    azimuth = jnp.stack([-offset[:, 1], offset[:, 0], jnp.zeros(n)], axis=1) / planar[:, None]
    velocity = jnp.sqrt(central.gravitational_parameter / planar)[:, None] * azimuth
    velocity = velocity + dispersion * jax.random.normal(velocity_key, (n, 3))
    if not bool(np.all(boundary.contains(np.asarray(position)))):
        raise ValueError("keplerian_ring: the ring does not fit the box; enlarge the box or narrow the ring")
    return position, velocity


__all__ = [
    "box_side",
    "cubic_lattice",
    "hcp_lattice",
    "keplerian_ring",
    "maxwellian_velocities",
    "placement",
    "random_gas",
    "volume_fraction",
    "without_overlaps",
]
