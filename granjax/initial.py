"""Initial conditions: non-overlapping positions and Maxwellian velocities, reproducible from a key."""

import math

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial import cKDTree

from granjax._validation import require_in_range
from granjax.analysis.observables import granular_temperature, momentum
from granjax.runtime import compiler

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
    searches only around the spheres it redrew: on one core N = 1e4 takes ~0.15 s and N = 1e5
    ~2 s at nu = 0.076 (the first call of a process ~0.9 s more, compiling the draw); above
    nu ~ 0.35 redrawing stalls and the lattices are the way to go.
    """
    radius = np.asarray(radius, dtype=float)
    nu = volume_fraction(radius, boundary)
    require_in_range("volume_fraction", nu, 0.0, RANDOM_CLOSE_PACKING, low_open=True, high_open=True)
    n = radius.shape[0]
    box = np.asarray(boundary.box, dtype=float)
    low = radius[:, None] if boundary.kind == "walls" else np.zeros(1)
    span = box - 2.0 * low if boundary.kind == "walls" else box

    def draw(key):
        return low + jax.random.uniform(key, (n, 3), dtype=float) * span

    return without_overlaps(key, draw, radius, boundary, max_sweeps=max_sweeps)


def without_overlaps(key, draw, radius, boundary, *, max_sweeps=2000, partner=None):
    """Positions from ``draw(key) -> [N, 3]``, conditioned on no two spheres overlapping.

    Sweep after sweep, one sphere of every overlapping pair (the higher index) takes its
    position from a fresh draw (see :func:`random_gas`); raises RuntimeError if overlaps remain
    after ``max_sweeps``. ``partner`` [N] (indices) ties spheres whose draws are made together:
    one is redrawn with the other, so a symmetry that ``draw`` builds in survives.
    The overlaps are found on the host with a k-d tree (:class:`scipy.spatial.cKDTree`, exact
    distances, periodic images through its ``boxsize``); after the first sweep only around the
    spheres just redrawn, as a pair of two that stayed was already free of overlap. The draw runs
    op by op (JAX compiles each random primitive once per shape), so a new ``draw`` per call, as
    every ensemble member makes, compiles nothing again.
    """
    radii = np.asarray(radius, dtype=float)
    reach = 2.0 * float(np.max(radii))
    box = np.asarray(boundary.box, dtype=float) if boundary.kind == "periodic" else None

    def redrawn(key, position, redraw):
        key, subkey = jax.random.split(key)
        return key, np.where(redraw[:, None], np.asarray(draw(subkey)), position)

    moved = np.ones(len(radii), bool)
    key, position = redrawn(key, np.zeros((len(radii), 3)), moved)  # the first draw: every sphere
    for sweep in range(max_sweeps + 1):
        redraw = _overlapping(np.asarray(position), moved, radii, reach, box)
        if partner is not None:
            redraw |= redraw[np.asarray(partner)]
        if not redraw.any():
            return jnp.asarray(position)
        if sweep == max_sweeps:
            break
        key, position = redrawn(key, position, redraw)
        moved = redraw
    raise RuntimeError(
        f"overlaps remain after {max_sweeps} sweeps of redrawing at volume fraction "
        f"{volume_fraction(radius, boundary):.3f} of the box; use placement 'cubic' or 'hcp' for dense packings, "
        "or a wider ring"
    )


def _overlapping(position, moved, radius, reach, box):
    """[N] bool: the higher index of every overlapping pair with at least one sphere in
    ``moved`` (positions [N, 3] [m], ``reach`` >= every sum of radii, ``box`` the periodic
    edges or None)."""
    if box is not None:  # the tree wants [0, L): wrap, and a coordinate that rounds to L is 0
        position = np.mod(position, box)
        position[position >= box] = 0.0
    everyone = cKDTree(position, boxsize=box)
    movers = np.flatnonzero(moved)
    near = cKDTree(position[movers], boxsize=box).sparse_distance_matrix(everyone, reach, output_type="ndarray")
    first, second = movers[near["i"]], near["j"]
    overlapping = (first != second) & (near["v"] < radius[first] + radius[second])
    redraw = np.zeros(len(radius), bool)
    redraw[np.maximum(first, second)[overlapping]] = True
    return redraw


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
    return _maxwellian(key, jnp.asarray(mass, dtype=float), jnp.asarray(temperature, dtype=float))


@compiler.jit
def _maxwellian(key, mass, temperature):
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
