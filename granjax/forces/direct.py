"""Direct summation of the long-range pair interaction (thesis sec 3.2, eqs 2.1-2.3, 2.11).

``phi_ij = -k c_i c_j / r^s`` and ``F_i = -s k c_i c_j r_ij / r^(s+2)``, r_ij = r_i - r_j; k > 0
attracts. The sum is tiled: targets in tiles of ``tile`` rows are mapped over, sources are
scanned in tiles, so memory is O(tile^2), never N x N.

Images: ``"open"`` (all pairs, as in free space or between walls); ``"minimum_image"``
(particle-centred nearest image in a periodic box); ``"sphere"`` (minimum image with the outer
cut-off r_oco = L_min/2 of eq 3.17); ``"shifted"`` (the cut-off with the force shifted to vanish
at r_oco, eq 3.18; the potential is its consistent integral ``phi(r) - phi(r_oco) -
(r - r_oco) phi'(r_oco)``, because the potential printed in eq 3.18 is not the antiderivative of
the force printed beside it); ``"cell_image"`` (each pair through the image whose linked cell lies
in the 3^H-cell cube centred on the target's cell: what periodic HLC covers).
"""

from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import (
    is_traced,
    require_choice,
    require_finite,
    require_in_range,
)
from granjax.forces.cells import cell_index
from granjax.forces.kernel import (
    floating,
    in_precision,
    inverse_power,
    inverse_square,
    screened_pair,
)
from granjax.forces.term import LongRangeTerm
from granjax.registry import DirectSettings
from granjax.runtime import compiler

IMAGES = ("open", "minimum_image", "sphere", "shifted", "cell_image")
NEAREST_IMAGE = ("minimum_image", "sphere", "shifted")  # each pair through its nearest image


def _pair_terms(components, target_charge, source_charge, strength, exponent, valid, images, cutoff, screening=0.0):
    """Per-pair (g, potential) with force = g * (dx, dy, dz), for separation components (dx, dy, dz).

    ``screening`` alpha > 0 (s = 1 only) gives the real-space Ewald kernel erfc(alpha r)/r.
    ``valid=None`` (open and nearest-image sums only) promises that every pair at r = 0 has a
    zero coupling (no self pairs among them): nothing is masked, and r^2 is only kept from zero
    (at :func:`_floor`) so that those pairs give 0 rather than 0 x inf.
    """
    dx, dy, dz = components
    r2 = dx * dx + dy * dy + dz * dz
    if valid is None:
        safe_r2 = jnp.maximum(r2, _floor(r2.dtype, exponent))
        coupling = (strength * target_charge) * source_charge
    else:
        valid = valid & (r2 > 0.0)
        if images in ("sphere", "shifted"):
            valid = valid & (r2 < cutoff**2)
        safe_r2 = jnp.where(valid, r2, 1.0)
        # one mask, on the coupling, zeroes every term below (a select per output cost ~4 %)
        coupling = jnp.where(valid, (strength * target_charge) * source_charge, 0.0)
    inv_rs = inverse_power(safe_r2, exponent)
    potential = -coupling * inv_rs
    # F = -dphi/dr rhat with dphi/dr = s k c c / r^(s+1): g = F/|r| per unit separation
    g = exponent * potential * inverse_square(inv_rs, safe_r2, exponent)
    if images == "shifted":
        # r and 1/r without a square root or a divide where r^-s is 1/r
        r = safe_r2 * inv_rs if exponent == 1.0 else jnp.sqrt(safe_r2)
        inverse_r = inv_rs if exponent == 1.0 else 1.0 / r
        inv_cut = cutoff ** (-exponent)
        slope_cut = coupling * (exponent * inv_cut / cutoff)  # phi'(r_oco)
        potential = potential + coupling * inv_cut - (r - cutoff) * slope_cut  # phi - phi(rc) - (r - rc) phi'(rc)
        g = g + slope_cut * inverse_r
    if screening:
        g, potential = screened_pair(safe_r2, coupling, screening, exact=True)
    return g, potential


def _floor(dtype, exponent):
    """The r^2 at which the unmasked pair terms clamp, in the sum's units: r^-(s+2) there is a
    thousandth of the dtype's largest number (float64, s = 1: r = 1e-102; float32: 1e-12), so
    every product of a zero coupling stays 0, whatever the order fast math picks. Two distinct
    charged particles at one point (never in a gas with contacts) then add no force but a
    potential of ~1e102 k c c, where a mask would have dropped their pair unseen."""
    return float(jnp.finfo(dtype).max / 1e3) ** (-1.0 / (0.5 * exponent + 1.0))


def _sum_rows(values):
    """Row sums of several [T, S] arrays in one variadic reduction (no large temporaries)."""
    zeros = tuple(jnp.zeros((), v.dtype) for v in values)
    return jax.lax.reduce(values, zeros, lambda a, b: tuple(x + y for x, y in zip(a, b)), (1,))


def pair_sum(positions, charges, strength, *, box=None, images="open", exponent=1.0, levels=None, tile=64,
             source_tile=131072, screening=0.0):
    """Forces [N, 3] and per-particle potential energies [N] (phi_i summed over j != i).

    The total potential energy is ``0.5 * sum(potentials)``. ``levels`` is H for
    ``images="cell_image"`` (3^H linked cells per axis); ``screening`` > 0 is the real-space
    part of an Ewald sum (see :mod:`granjax.forces.pme`). Jittable for fixed shapes.
    Targets are mapped in tiles of ``tile``, sources scanned in chunks of ``source_tile``;
    coordinates are split into components and the four sums are one variadic reduction,
    which is ~7x faster on CPU than summing [T, S, 3] arrays (2.5 ns per pair, N = 4096).
    The reduction is fused, so a chunk holds no [tile, chunk] array; each further chunk cost
    ~5 % (N = 2e4: 0.93 ns a pair in one, 0.99 in two), hence chunks of up to 2^17 sources.
    A cubic box known at trace time is summed in box units (:func:`_cube_side`).
    For "open" and "minimum_image" a target tile sums its own tile's sources (its self pairs)
    with the mask and all others without one, the own tile's charges zeroed there: the
    compare and select of the mask were ~7 % of a pair's time.
    """
    positions = floating(positions)
    charges = floating(charges, positions)
    strength = floating(strength, positions)
    dtype = positions.dtype
    side = _cube_side(box) if images in NEAREST_IMAGE else None
    if side is not None:
        # in box units the wrap is one rounding and one subtraction per axis; phi and F are
        # homogeneous in r, so the box returns as L^-s in the coupling and 1/L on the forces
        positions = positions * (1.0 / side)
        strength = strength * side**-exponent
        screening = screening * side
        box = 1.0
    n = positions.shape[0]
    tile = int(min(tile, max(n, 1)))
    # equal source chunks of at most ~source_tile, whole tiles each: the padding stays under a
    # tile per chunk (N = 2e4 in chunks of 16384 padded the sources to 32768)
    chunks = -(-n // source_tile)
    per_chunk = -(-n // chunks)
    chunk = -(-per_chunk // tile) * tile
    padded = chunks * chunk
    pos = jnp.concatenate([positions, jnp.zeros((padded - n, 3), dtype)])
    chg = jnp.concatenate([charges, jnp.zeros((padded - n,), dtype)])
    box_array = None if box is None else jnp.broadcast_to(jnp.asarray(box, dtype=dtype), (3,))
    cutoff = None if box_array is None else 0.5 * jnp.min(box_array)
    inverse_box = None if box_array is None else 1.0 / box_array  # a product in the loop, not a divide
    if images == "cell_image":
        cells = 3**levels
        width = box_array / cells
        cell = cell_index(pos, width, cells)

    def components(ti, si):
        out = []
        for a in range(3):
            d = pos[ti, a][:, None] - pos[si, a][None, :]
            if side is not None:
                d = d - jnp.round(d)
            elif images in NEAREST_IMAGE:
                d = d - box_array[a] * jnp.round(d * inverse_box[a])
            elif images == "cell_image":
                offset = cell[ti, a][:, None] - cell[si, a][None, :]
                half = (cells - 1) // 2
                wrapped = jnp.mod(offset + half, cells) - half
                d = d - (offset - wrapped) * width[a]  # whole boxes: (offset - wrapped)/cells of them
            out.append(d)
        return out

    unmasked = images in ("open", "minimum_image") and not screening

    def tile_sums(ti, si, source_charges, valid):
        d = components(ti, si)
        g, p = _pair_terms(d, chg[ti][:, None], source_charges[None, :], strength, exponent, valid, images, cutoff,
                           screening)
        return _sum_rows((g * d[0], g * d[1], g * d[2], p))

    def target_tile(start):
        ti = start + jnp.arange(tile)
        # self pairs have r = 0 and are dropped by the mask; padded sources carry zero charge
        if unmasked:
            source_charges = jax.lax.dynamic_update_slice_in_dim(chg, jnp.zeros(tile, dtype), start, 0)
            own = tile_sums(ti, ti, chg[ti], jnp.ones((tile, tile), bool))  # the scan starts from these
        else:
            source_charges = chg
            own = (jnp.zeros(tile, dtype),) * 4

        def source_chunk(carry, source_start):
            si = source_start + jnp.arange(chunk)
            valid = None if unmasked else jnp.ones((tile, chunk), bool)
            sums = tile_sums(ti, si, source_charges[si], valid)
            return tuple(c + s for c, s in zip(carry, sums)), None

        (fx, fy, fz, p), _ = jax.lax.scan(source_chunk, own, jnp.arange(0, padded, chunk))
        return jnp.stack([fx, fy, fz], axis=1), p

    forces, potentials = jax.lax.map(target_tile, jnp.arange(0, padded, tile))
    forces = forces.reshape(-1, 3)[:n]
    return (forces if side is None else forces * (1.0 / side)), potentials.reshape(-1)[:n]


def _cube_side(box):
    """The edge of a cubic box known at trace time, else None (a traced or non-cubic box)."""
    if box is None or is_traced(*jax.tree_util.tree_leaves(box)):
        return None
    edges = np.broadcast_to(np.asarray(box, dtype=float), (3,))
    return float(edges[0]) if np.all(edges == edges[0]) else None


def _check(positions, charges, box, periodic):
    if is_traced(positions, charges):
        return
    require_finite("positions", positions)
    require_finite("charges", charges)
    positions = np.asarray(positions)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise ValueError(f"positions must have shape (N, 3), got {positions.shape}")
    if np.shape(charges) != positions.shape[:1]:
        raise ValueError(f"charges must have shape ({positions.shape[0]},), got {np.shape(charges)}")
    if periodic and box is None:
        raise ValueError("periodic = True needs a box (a scalar or a length-3 array) [m]")
    if box is not None:
        box = np.broadcast_to(np.asarray(box, dtype=float), (3,))
        require_in_range("box", box, 0.0, low_open=True)
        outside = np.any((positions < 0.0) | (positions > box), axis=1)
        if np.any(outside):
            k = int(np.argmax(outside))
            raise ValueError(f"positions[{k}] = {positions[k].tolist()} lies outside the box [0, {box.tolist()}]; "
                             "positions must lie in [0, box) when a box is given")


def direct(positions, charges, strength, *, box=None, periodic=False, images=None, exponent=1.0):
    """Exact long-range forces [N, 3] in [N] by direct summation (eqs 2.3, 2.11).

    Args:
      positions: [N, 3] in [0, box) when a box is given [m]; charges: [N] (any sign).
      strength: k of eq 2.1 (k > 0 attracts; thesis: k = -c G).
      box, periodic: periodic=True uses the particle-centred minimum image.
      images: override ("open", "minimum_image", "sphere", "shifted"); see the module doc.
      exponent: s of eq 2.1.
    """
    return _public_sum(positions, charges, strength, box, periodic, images, exponent)[0]


@dataclass(frozen=True)
class DirectTerm(LongRangeTerm):
    """The exact pair sum as a run's long-range term (scene ``method = "direct"``).

    Attributes:
      images: "open" (walls, open boxes) or a periodic choice ("minimum_image", "sphere",
        "shifted"; eqs 3.17-3.18), as in :func:`direct`.
      box: box edges [m] (periodic images only).
      precision: "float64", or "float32" for the pair sum (forces returned in the caller's).
    """

    Settings = DirectSettings

    images: str = "open"
    box: tuple | None = None
    precision: str = "float64"

    def __call__(self, positions, charges, strength, state=None):
        force, potentials = in_precision(partial(pair_sum, box=self.box, images=self.images), self.precision,
                                         positions, charges, strength)
        return force, 0.5 * jnp.sum(potentials), jnp.zeros((), bool), state

    @classmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        return cls(images=settings.images if periodic else "open", box=tuple(box), precision=settings.precision)


def direct_energy(positions, charges, strength, *, box=None, periodic=False, images=None, exponent=1.0):
    """Total long-range potential energy 1/2 sum_i sum_j phi_ij [J] of the same sum as :func:`direct`."""
    return 0.5 * jnp.sum(_public_sum(positions, charges, strength, box, periodic, images, exponent)[1])


_compiled_pair_sum = compiler.jit(pair_sum, static_argnames=("box", "images", "exponent"))


def _public_sum(positions, charges, strength, box, periodic, images, exponent):
    """:func:`pair_sum` for the public functions, checked, compiled once per shapes, box and images."""
    _check(positions, charges, box, periodic)
    images = images or ("minimum_image" if periodic else "open")
    require_choice("images", images, set(IMAGES) - {"cell_image"})
    if is_traced(*jax.tree_util.tree_leaves((positions, charges, strength, box))):
        return pair_sum(positions, charges, strength, box=box, images=images, exponent=exponent)
    if box is not None:
        box = tuple(np.broadcast_to(np.asarray(box, dtype=float), (3,)).tolist())
    return _compiled_pair_sum(positions, charges, strength, box=box, images=images, exponent=float(exponent))


def direct_on(targets, positions, charges, strength, *, exponent=1.0, tile=16, box=None, screening=0.0):
    """Direct forces [M, 3] on the particles ``targets`` [M] from all others: open boundaries, or
    through the nearest image when ``box`` is given (``screening`` > 0: the erfc-screened
    real-space part of an Ewald sum, as in :func:`pair_sum`).

    O(M N): the exact reference for a sample of targets where the full sum is too slow (the
    accuracy check of :func:`granjax.forces.p3m.for_tolerance`, benchmarks at N = 1e5, the real
    space of :func:`granjax.forces.ewald.ewald_on`).
    """
    positions = jnp.asarray(positions, dtype=float)
    charges = jnp.asarray(charges, dtype=float)
    targets = jnp.asarray(targets)
    m = targets.shape[0]
    padded = -(-m // tile) * tile
    index = jnp.concatenate([targets, jnp.full((padded - m,), targets[0])]).reshape(-1, tile)
    valid = jnp.ones(positions.shape[0], bool)
    side = None if box is None else jnp.broadcast_to(jnp.asarray(box, dtype=float), (3,))
    images = "open" if box is None else "minimum_image"

    def chunk(ti):
        d = [positions[ti, a][:, None] - positions[None, :, a] for a in range(3)]
        if side is not None:
            d = [x - side[a] * jnp.round(x / side[a]) for a, x in enumerate(d)]
        g, _ = _pair_terms(d, charges[ti][:, None], charges[None, :], strength, exponent, valid[None, :], images, None,
                           screening)
        return jnp.stack(_sum_rows((g * d[0], g * d[1], g * d[2])), axis=1)

    return jax.lax.map(chunk, index).reshape(-1, 3)[:m]
