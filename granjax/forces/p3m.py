"""P3M for open and wall-bounded boxes: the accuracy-controlled long-range method (issue 3, item 4).

The 1/r kernel is split with a Gaussian of scale r_s (Ewald; Hockney & Eastwood 1988, ch. 7;
the TreePM split of GADGET-2): ``1/r = erfc(r/2r_s)/r + erf(r/2r_s)/r``.

* Short range: every pair closer than the cut-off r_c acts exactly through erfc(r/2r_s)/r (its
  potential shifted by a constant to vanish at r_c, so that pairs crossing it conserve energy). Pairs
  are found in a linked-cell table with cells at least r_c wide (27 neighbour cells); a cell
  fuller than the table's capacity raises the overflow flag, so no pair is lost silently.
* Long range: the smooth erf(r/2r_s)/r acts through a mesh of spacing h. Charges are assigned
  to the nodes by the triangular-shaped cloud (TSC), convolved by FFT with the kernel sampled on
  a zero-padded grid at least twice the mesh (no periodic images: open boundaries are exact,
  Hockney & Eastwood sec 6-5-4), whose transform is divided by the TSC window squared
  (deconvolution of assignment and interpolation). The potential is interpolated back by TSC
  and the force is its gradient, which is the exact negative gradient of the mesh energy
  ``E = -k/2 rho^T K rho``: an elastic run conserves the method's own energy.

Errors come from cutting the short part at r_c (the pair force left out decays like
``exp(-(r_c/2r_s)^2)``) and from the mesh (aliasing and the anisotropy of the TSC cloud), set
by r_s/h. Both depend only on ``a = r_s/h`` and ``kappa = r_c/r_s``; the spacing h then only
trades mesh work (FFTs of ~(2L/h)^3 points) against pair work (~27 n r_c^3 pairs per particle).
:func:`for_tolerance` chooses a and kappa from a measured error table and h from a cost model,
and checks each candidate against the direct sum on a sample of targets. Exponent s = 1 only.
"""

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from granjax._validation import require_in_range
from granjax.constants import P3M_REACHABLE_TOLERANCE
from granjax.forces.cells import cell_table
from granjax.memory import FLOAT, require_memory

_STENCIL = np.array([-1, 0, 1])


def _erfc(x, gauss):
    """erfc(x) for x >= 0 from exp(-x^2), Abramowitz & Stegun 7.1.26 (absolute error < 1.5e-7).

    Cheaper than jax.scipy.special.erfc inside the pair loop, where exp(-x^2) is needed anyway.
    """
    t = 1.0 / (1.0 + 0.3275911 * x)
    return t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429)))) * gauss


def _fft_size(n):
    """Smallest integer >= n whose prime factors are 2, 3 and 5 (fast FFT lengths)."""
    while True:
        m = n
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        if m == 1:
            return n
        n += 1


@dataclass(frozen=True)
class P3M:
    """Static description of one P3M evaluation (hashable: it fixes compiled shapes).

    Attributes:
      box: edge lengths [m]; positions lie in [0, box).
      spacing: mesh spacing h [m].
      split: Gaussian split scale r_s [m].
      cutoff: short-range cut-off r_c [m].
      capacity: particle slots per short-range cell.
    """

    box: tuple
    spacing: float
    split: float
    cutoff: float
    capacity: int

    def __post_init__(self):
        object.__setattr__(self, "box", tuple(float(x) for x in np.broadcast_to(np.asarray(self.box, float), (3,))))
        for name in ("spacing", "split", "cutoff"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "capacity", int(self.capacity))
        require_in_range("spacing", self.spacing, 0.0, low_open=True)
        require_in_range("split", self.split, 0.0, low_open=True)
        require_in_range("cutoff", self.cutoff, 0.0, low_open=True)
        require_in_range("capacity", self.capacity, 1)
        require_memory(f"P3M mesh spacing = {self.spacing:.3g} m (FFT grid {self.fft_shape}) with capacity = "
                       f"{self.capacity} per cell", self.memory_estimate(),
                       "ask for a looser tolerance (a coarser mesh) or a smaller box")

    def memory_estimate(self, tile=128):
        """Peak bytes (see :mod:`granjax.memory`): four float64 copies of the zero-padded FFT grid
        (building the kernel on the host, then density, transform and potential in the evaluation;
        XLA's analysis counts 2.1-2.7 of them) and a tile of targets' 27 x capacity short-range slots."""
        return 4 * math.prod(self.fft_shape) * FLOAT + tile * 27 * self.capacity * 60

    # geometry --------------------------------------------------------------------------------
    @property
    def nodes(self):
        """Mesh nodes per axis, an odd number centred on the box centre, reaching a node past each face.

        Centring matters for thin boxes: particles near the mid-plane then sit near a node plane,
        where the TSC cloud is mirror-symmetric and gives no spurious normal force (particles all
        a quarter cell off a node plane got a coherent z-force 40 % of the in-plane RMS).
        """
        return tuple(2 * int(math.ceil(0.5 * b / self.spacing)) + 3 for b in self.box)

    @property
    def fft_shape(self):
        """Zero-padded FFT grid: every node separation -(G-1) .. G-1 is represented once."""
        return tuple(_fft_size(2 * g - 1) for g in self.nodes)

    @property
    def cells(self):
        """Short-range linked cells per axis, each at least r_c wide."""
        return tuple(max(1, int(b // self.cutoff)) for b in self.box)

    @cached_property
    def kernel(self):
        """Transform of erf(r/2r_s)/r on the padded grid, divided by the TSC window squared [rfft shape]."""
        axes = [np.where(np.arange(p) < (p + 1) // 2, np.arange(p), np.arange(p) - p) * self.spacing
                for p in self.fft_shape]
        x, y, z = np.meshgrid(*axes, indexing="ij", sparse=True)
        with jax.ensure_compile_time_eval():  # a constant of the structure, also when first asked for under jit
            r = jnp.sqrt(jnp.asarray(x**2 + y**2 + z**2))
            smooth = jnp.where(r > 0, jax.scipy.special.erf(r / (2 * self.split)) / jnp.where(r > 0, r, 1.0),
                               1.0 / (math.sqrt(math.pi) * self.split))
            transform = np.asarray(jnp.fft.rfftn(smooth).real)
        window = [np.sinc(np.fft.fftfreq(p)) ** 3 for p in self.fft_shape[:2]]
        window.append(np.sinc(np.fft.rfftfreq(self.fft_shape[2])) ** 3)
        tsc = window[0][:, None, None] * window[1][None, :, None] * window[2][None, None, :]
        return transform / tsc**2

    @cached_property
    def self_kernel(self):
        """[27, 27] mesh interaction between the TSC stencil nodes of one particle (its self term)."""
        with jax.ensure_compile_time_eval():
            local = np.asarray(jnp.fft.irfftn(jnp.asarray(self.kernel), s=self.fft_shape))
        stencil = np.stack(np.meshgrid(_STENCIL, _STENCIL, _STENCIL, indexing="ij"), -1).reshape(-1, 3)
        offset = stencil[:, None, :] - stencil[None, :, :]
        return local[offset[..., 0], offset[..., 1], offset[..., 2]]

    # short range ------------------------------------------------------------------------------
    def _cell(self, positions):
        width = jnp.asarray(self.box) / jnp.asarray(self.cells)
        return jnp.clip(jnp.floor(positions / width).astype(jnp.int32), 0, jnp.asarray(self.cells) - 1)

    def _flat_id(self, cell):
        _, ny, nz = self.cells
        return (cell[..., 0] * ny + cell[..., 1]) * nz + cell[..., 2]

    def cell_table(self, positions):
        """[cells, capacity] particle indices per short-range cell (N pads) and the fullest count."""
        return cell_table(self._flat_id(self._cell(positions)), int(np.prod(self.cells)), self.capacity)

    @cached_property
    def neighbour_cells(self):
        """[cells, 27] flat ids of each short-range cell's neighbours; outside the box: the empty cell ``cells``."""
        grid = np.stack(np.meshgrid(*[np.arange(c) for c in self.cells], indexing="ij"), -1).reshape(-1, 1, 3)
        relative = np.stack(np.meshgrid(_STENCIL, _STENCIL, _STENCIL, indexing="ij"), -1).reshape(1, -1, 3)
        target = grid + relative
        inside = np.all((target >= 0) & (target < np.asarray(self.cells)), axis=-1)
        return np.where(inside, np.asarray(self._flat_id(target)), int(np.prod(self.cells)))

    def _short(self, positions, charges, strength, table, tile=128):
        """Exact erfc-screened forces [N, 3] and potentials [N] of all pairs closer than r_c.

        Targets in cell order (neighbouring targets read the same source blocks), each against
        the ``27 x capacity`` slots of its neighbour cells gathered as contiguous blocks;
        coordinates split into components. This beat cell-against-cell blocks, which pay for the
        empty slots of the target cells too (1.9 s against 3.7 s at N = 1e5, 20 slots per cell).
        """
        n = positions.shape[0]
        cells, capacity = table.shape
        # slot N (and the extra empty cell) holds a zero charge far from everything
        slots = jnp.concatenate([table, jnp.full((1, capacity), n, jnp.int32)])
        ext_positions = jnp.concatenate([positions, jnp.full((1, 3), 1e3 * max(self.box))])
        ext_charges = jnp.concatenate([charges, jnp.zeros((1,))])
        cell_positions, cell_charges = ext_positions[slots], ext_charges[slots]  # [cells + 1, capacity, (3)]
        ids = self._flat_id(self._cell(positions))
        order = jnp.argsort(ids)
        padded = -(-n // tile) * tile
        targets = jnp.concatenate([order, jnp.full((padded - n,), n)]).reshape(-1, tile)
        target_cells = jnp.concatenate([ids, jnp.full((1,), cells)])[targets]
        neighbours = jnp.asarray(np.concatenate([self.neighbour_cells, np.full((1, 27), cells)]))
        split = 2.0 * self.split
        # phi_s shifted to vanish at r_c: a pair crossing the cut-off leaves the energy continuous
        edge = math.erfc(self.cutoff / split) / self.cutoff

        def one(i, cell):
            source = cell_positions[neighbours[cell]].reshape(-1, 3)
            d = [ext_positions[i, a] - source[:, a] for a in range(3)]
            r2 = d[0] ** 2 + d[1] ** 2 + d[2] ** 2
            use = (r2 < self.cutoff**2) & (r2 > 0.0)
            inverse = jax.lax.rsqrt(jnp.where(use, r2, 1.0))
            scaled = r2 * inverse / split
            gauss = jnp.exp(-scaled * scaled)
            coupling = jnp.where(use, strength * ext_charges[i] * cell_charges[neighbours[cell]].reshape(-1), 0.0)
            screened = -coupling * _erfc(scaled, gauss) * inverse  # phi_s = erfc(r/2r_s)/r
            # F_i = k c_i c_j phi_s'(r) d/r
            g = (screened - coupling * gauss * (2.0 / (math.sqrt(math.pi) * split))) * inverse**2
            return jnp.stack([jnp.sum(g * component) for component in d]), jnp.sum(screened + coupling * edge)

        force, potential = jax.lax.map(lambda x: jax.vmap(one)(*x), (targets, target_cells))
        index = targets.reshape(-1)
        forces = jnp.zeros((n + 1, 3)).at[index].set(force.reshape(-1, 3))[:n]
        potentials = jnp.zeros((n + 1,)).at[index].set(potential.reshape(-1))[:n]
        return forces, potentials

    # long range -------------------------------------------------------------------------------
    def _mesh(self, positions, charges, strength):
        """Mesh forces [N, 3] and potentials [N] of the smooth erf part (self term removed)."""
        h = self.spacing
        centre = 0.5 * jnp.asarray(self.box)
        u = (positions - centre) / h + jnp.asarray([(g - 1) // 2 for g in self.nodes])
        nearest = jnp.round(u).astype(jnp.int32)
        delta = u - nearest
        weight = jnp.stack([0.5 * (0.5 - delta) ** 2, 0.75 - delta**2, 0.5 * (0.5 + delta) ** 2], axis=-1)
        slope = jnp.stack([-(0.5 - delta), -2.0 * delta, 0.5 + delta], axis=-1) / h
        index = nearest[..., None] + jnp.asarray(_STENCIL)  # [N, axis, stencil]
        px, py, pz = self.fft_shape
        flat = (index[:, 0, :, None, None] * py + index[:, 1, None, :, None]) * pz + index[:, 2, None, None, :]
        wx, wy, wz = weight[:, 0, :, None, None], weight[:, 1, None, :, None], weight[:, 2, None, None, :]
        cloud = (wx * wy * wz).reshape(-1, 27)
        gradients = jnp.stack([(slope[:, 0, :, None, None] * wy * wz).reshape(-1, 27),
                               (wx * slope[:, 1, None, :, None] * wz).reshape(-1, 27),
                               (wx * wy * slope[:, 2, None, None, :]).reshape(-1, 27)], axis=1)  # [N, 3, 27]
        density = jax.ops.segment_sum((charges[:, None] * cloud).ravel(), flat.ravel(), px * py * pz)
        potential_grid = jnp.fft.irfftn(jnp.fft.rfftn(density.reshape(self.fft_shape)) * self.kernel, s=self.fft_shape)
        # a particle's own cloud acts on it through the mesh (a position-dependent self-force and
        # self-energy, ~0.3 % of 1/r_s^2 at r_s = h: as large as the pair force at 8 r_s); removed exactly
        others = potential_grid.ravel()[flat.reshape(-1, 27)] - charges[:, None] * (cloud @ jnp.asarray(self.self_kernel))
        field = jnp.einsum("nak,nk->na", gradients, others)
        interpolated = jnp.sum(cloud * others, axis=1)
        return strength * charges[:, None] * field, -strength * charges * interpolated

    def __call__(self, positions, charges, strength):
        """Forces [N, 3], per-particle potentials [N] (energy = sum/2) and the cell overflow flag."""
        positions = jnp.asarray(positions, dtype=float)
        charges = jnp.asarray(charges, dtype=float)
        table, occupancy = self.cell_table(positions)
        short_force, short_potential = self._short(positions, charges, strength, table)
        mesh_force, mesh_potential = self._mesh(positions, charges, strength)
        return short_force + mesh_force, short_potential + mesh_potential, occupancy > self.capacity


# (a = r_s/h, kappa = r_c/r_s) from cheap to accurate, with the relative RMS force error measured
# on homogeneous open cubes (N = 2e3 .. 1e5; the error falls with N) and thin rings
# (benchmarks/p3m.py): the worse of the two is listed.
SETTINGS = (
    (1.0, 3.0, 8e-3),
    (1.0, 4.0, 2e-3),
    (1.5, 4.5, 1e-3),
    (2.0, 5.0, 7e-4),
    (3.0, 6.0, 5e-4),
    (4.0, 6.0, 4e-4),
)
_PAIR_SECONDS = 15e-9  # per candidate pair, f64, this 2-core CPU (benchmarks/p3m.py)
_MESH_SECONDS = 60e-9  # per point of the padded FFT grid, assignment and interpolation included
_MAX_MESH_POINTS = 2**25


def _occupancy(structure, positions):
    cell = np.clip(np.floor(positions / (np.asarray(structure.box) / np.asarray(structure.cells))).astype(int),
                   0, np.asarray(structure.cells) - 1)
    return int(np.bincount(np.ravel_multi_index(cell.T, structure.cells)).max())


def candidates(positions, box, split_ratio, cutoff_ratio):
    """P3M structures with ``a = split_ratio`` and ``kappa = cutoff_ratio`` for a range of spacings h,
    as (modelled seconds, structure) from cheap to dear: pair work ``27 N capacity`` against mesh
    work ``prod(fft_shape)``, each with the capacity these positions need."""
    positions = np.asarray(positions, dtype=float)
    n = len(positions)
    found = []
    for divisions in np.unique(np.geomspace(4, 1024, 40).astype(int)):
        h = max(box) / divisions
        trial = P3M(tuple(box), h, split_ratio * h, cutoff_ratio * split_ratio * h, capacity=1)
        points = int(np.prod(trial.fft_shape))
        if points > _MAX_MESH_POINTS:
            break
        capacity = _occupancy(trial, positions)
        found.append((_PAIR_SECONDS * 27 * n * capacity + _MESH_SECONDS * points,
                      dataclasses.replace(trial, capacity=capacity)))
    return sorted(found, key=lambda c: c[0])


def cheapest(positions, box, split_ratio, cutoff_ratio):
    """The structure of :func:`candidates` with the smallest modelled time."""
    return candidates(positions, box, split_ratio, cutoff_ratio)[0][1]


def sampled_error(structure, positions, charges, strength, samples=1024, seed=0):
    """Relative RMS force error of ``structure``: the RMS error against the open direct sum on
    ``samples`` random targets over the RMS of its own forces on all targets.

    The denominator uses every particle because the RMS force is dominated by the few particles
    with a close partner (exact in P3M's short range): a sample that misses them overstated the
    error 2.8x in a ring of 1e4 particles (2.5e-3 against 9.1e-4 over all targets).
    """
    from granjax.forces.direct import direct_on

    n = len(positions)
    targets = np.sort(np.random.default_rng(seed).choice(n, min(samples, n), replace=False))
    force = np.asarray(compiled(structure)(jnp.asarray(positions), jnp.asarray(charges), strength)[0])
    exact = np.asarray(direct_on(jnp.asarray(targets), positions, charges, strength))
    return float(np.sqrt(np.mean(np.sum((force[targets] - exact) ** 2, axis=1)) / np.mean(np.sum(force**2, axis=1))))


def for_tolerance(positions, charges, strength, *, box, tolerance, checks=8):
    """(structure, measured error): the cheapest P3M found to meet ``tolerance`` on the RMS force error.

    Candidates are the three cheapest spacings of every setting (:data:`SETTINGS`) from the
    first whose tabulated error is within the tolerance on, tried in order of modelled time;
    each is checked against the direct sum on 1024 random targets and accepted when the
    sampled error is at most 0.7 of the tolerance (the margin covers the sampling scatter of
    the RMS and configurations less favourable than the one checked as particles move). Trying
    other spacings and not only finer settings matters in thin boxes: in a ring 1 mm thick the
    normal force error was 2.4e-3 at h = 0.8 mm and 4e-4 at h = 1.1 mm or 0.6 mm.
    """
    require_in_range("tolerance", tolerance, P3M_REACHABLE_TOLERANCE, 1.0)
    box = tuple(float(x) for x in np.broadcast_to(np.asarray(box, float), (3,)))
    first = next((k for k, (_, _, error) in enumerate(SETTINGS) if error <= tolerance), len(SETTINGS) - 1)
    pool = sorted((c for a, kappa, _ in SETTINGS[first:] for c in candidates(positions, box, a, kappa)[:3]),
                  key=lambda c: c[0])
    best = None
    for _, structure in pool[:checks]:
        error = sampled_error(structure, positions, charges, strength)
        if error <= 0.7 * tolerance:
            return structure, error
        best = error if best is None else min(best, error)
    raise ValueError(f"tolerance = {tolerance:g} cannot be reached by P3M on this configuration: the best of {checks} "
                     f"candidates gave a relative RMS force error of {best:.2g} (needs <= {0.7 * tolerance:g}); "
                     f"allowed: tolerances above ~{best / 0.7:.2g}")


def for_run(positions, charges, *, box, tolerance, headroom=1.5):
    """The structure :func:`for_tolerance` picks on ``positions[0]`` ([M, N, 3]: ensemble members),
    with ``headroom`` times the fullest short-range cell of any member as its capacity (it grows on
    overflow during a run, see :class:`granjax.simulation.LongRange`)."""
    positions = np.asarray(positions, dtype=float)
    structure, _ = for_tolerance(positions[0], charges, 1.0, box=box, tolerance=tolerance)
    occupancy = max(_occupancy(structure, x) for x in positions)
    return dataclasses.replace(structure, capacity=max(2, int(headroom * occupancy) + 1))


@lru_cache(maxsize=8)  # each holds its mesh kernel (134 MB for the N = 1e5 ring): keep few
def compiled(structure):
    """The jitted evaluation ``(positions, charges, strength) -> (forces, potentials, overflow)``."""
    return jax.jit(structure.__call__)


def p3m(positions, charges, strength, *, box, tolerance=1e-3):
    """Open/wall-bounded long-range forces [N, 3] meeting a relative RMS force error ``tolerance``.

    ``phi_ij = -k c_i c_j / r`` (k = ``strength`` > 0 attracts); positions in [0, box).
    """
    from granjax.forces.direct import _check

    _check(positions, charges, box, False)
    structure, _ = for_tolerance(positions, charges, strength, box=box, tolerance=tolerance)
    return compiled(structure)(jnp.asarray(positions, dtype=float), jnp.asarray(charges, dtype=float), strength)[0]
