"""P3M: the accuracy-controlled long-range method, for open, wall-bounded and periodic boxes.

The 1/r kernel is split with a Gaussian of scale r_s (Ewald; Hockney & Eastwood 1988, ch. 7;
the TreePM split of GADGET-2): ``1/r = erfc(r/2r_s)/r + erf(r/2r_s)/r``.

* Short range: every pair closer than the cut-off r_c acts exactly through erfc(r/2r_s)/r
  (:mod:`granjax.forces.screened`: a linked-cell table, the nearest image when periodic, the
  potential shifted to vanish at r_c, overflow flagged, never a pair lost).
* Long range: the smooth erf(r/2r_s)/r acts through a mesh of spacing h. Charges are assigned
  to the nodes by a cloud of order p (3: TSC; 5, 7: the smoother B-spline clouds), convolved by
  FFT, interpolated back with the same cloud; the force is the gradient of the interpolation,
  the exact negative gradient of the mesh energy ``E = -k/2 rho^T K rho``, so an elastic run
  conserves the method's own energy. Each particle's own cloud is removed exactly.
  Open boxes: the kernel sampled on a zero-padded grid at least twice the mesh (no images,
  Hockney & Eastwood sec 6-5-4), divided by the window squared. Periodic boxes: the mesh tiles
  the box and the kernel is Ewald's reciprocal Green's function with Hockney & Eastwood's
  optimal factor for the cloud; k = 0 is left out (a uniform neutralising background), and
  Ewald's self and background energies are added, as in :func:`granjax.forces.pme`.

Errors come from cutting the short part at r_c (the pair force left out decays like
``exp(-(r_c/2r_s)^2)``) and from the mesh (aliasing and the anisotropy of the cloud), set by
the order and r_s/h. Both depend only on ``(p, a = r_s/h, kappa = r_c/r_s)``; the spacing h
then only trades mesh work against pair work (~27 n r_c^3 pairs per particle).
:func:`for_tolerance` chooses them from a measured error table and a cost model and checks each
candidate against the exact sum on a sample of targets (the direct sum, or the Ewald sum of
:mod:`granjax.forces.ewald` when periodic). Exponent s = 1 only.
"""

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from granjax._validation import require_choice, require_in_range
from granjax.constants import P3M_REACHABLE_TOLERANCE, PRECISIONS
from granjax.forces.kernel import KeptTerms, compiled_cache, in_precision
from granjax.forces.screened import ScreenedPairs
from granjax.forces.term import ScreenedTerm
from granjax.registry import P3MSettings
from granjax.runtime.memory import FLOAT, MemoryLimitError, require_memory

ORDERS = (3, 5, 7)


def _assignment_function(x, order):
    """The charge-assignment function of ``order`` p (Hockney & Eastwood eq 5-97: the cardinal
    B-spline of degree p - 1 centred on 0; p = 3 is TSC) at x in node units (numpy).

    Truncated-power form ``sum_k (-1)^k C(p, k) (x + p/2 - k)_+^(p-1) / (p-1)!``.
    """
    return sum((-1) ** k * math.comb(order, k) * np.maximum(x + 0.5 * order - k, 0.0) ** (order - 1)
               for k in range(order + 1)) / math.factorial(order - 1)


@lru_cache(maxsize=None)
def _assignment_coefficients(order):
    """[p powers, p nodes]: the weight W(delta - j) of cloud node j as a polynomial in the offset
    delta in [-1/2, 1/2] from the nearest node (one piece of the spline for each j)."""
    offsets = np.arange(order) - (order - 1) // 2
    sample = 0.5 * np.cos(np.pi * (np.arange(order) + 0.5) / order)  # Chebyshev nodes in [-1/2, 1/2]
    powers = sample[:, None] ** np.arange(order)
    return np.linalg.solve(powers, _assignment_function(sample[:, None] - offsets, order))


def _assignment(delta, order):
    """Weights [..., p] and their derivatives d/d(delta) of the p cloud nodes around the nearest one.

    A matrix product with the polynomial coefficients: evaluated once and stored, where an
    elementwise formula was fused into every cloud node by XLA (16 ms of 26 at order 5, N = 5832).
    """
    coefficients = _assignment_coefficients(order).astype(delta.dtype)
    # delta^k by repeated products: a power with an array of exponents became a general pow,
    # 1.1 ms a thesis step at order 5 (~13 ns a value)
    powers = [jnp.ones_like(delta)]
    for _ in range(order - 1):
        powers.append(powers[-1] * delta)
    powers = jnp.stack(powers, axis=-1)
    slopes = np.arange(1, order)[:, None] * coefficients[1:]
    return powers @ coefficients, powers[..., :-1] @ slopes


def _autocorrelation(weight, slope):
    """The cloud's autocorrelation folded onto o >= 0 and its derivative, over the last axis:
    ``A(0)`` and ``2 A(o)`` for o = 1 .. p-1, with A(o) = sum_j w_j w_(j+o).

    A(-o) = A(o), and the mesh's self interaction S is even along each axis (its kernel is even
    in every wave-vector component), so ``sum_o S(o) A_x A_y A_z`` over the (2p-1)^3 offsets is
    the sum over the p^3 non-negative ones of S times the folded A's."""
    order = weight.shape[-1]
    values, slopes = [], []
    for o in range(order):
        a, b = weight[..., :order - o], weight[..., o:]
        fold = 1.0 if o == 0 else 2.0
        values.append(fold * jnp.sum(a * b, axis=-1))
        slopes.append(fold * jnp.sum(slope[..., :order - o] * b + a * slope[..., o:], axis=-1))
    return jnp.stack(values, axis=-1), jnp.stack(slopes, axis=-1)


# one particle's cloud as a p x p x p block of the grid at its corner node: a windowed scatter and
# gather do one index computation per particle where flat ones did p^3 (the gather 3x faster)
_SCATTER_WINDOW = lax.ScatterDimensionNumbers(update_window_dims=(1, 2, 3), inserted_window_dims=(),
                                              scatter_dims_to_operand_dims=(0, 1, 2))
_GATHER_WINDOW = lax.GatherDimensionNumbers(offset_dims=(1, 2, 3), collapsed_slice_dims=(), start_index_map=(0, 1, 2))
# periodic corners are wrapped onto the mesh, whose padding holds every cloud: no bounds checks
_IN_BOUNDS = lax.GatherScatterMode.PROMISE_IN_BOUNDS


def _fold(grid, half, order):
    """The periodic mesh from a grid padded by ``half`` nodes before and ``order - 1 - half`` after
    each axis: the padding's charge added onto the nodes it wraps to."""
    for axis in range(3):
        nodes = grid.shape[axis] - (order - 1)

        def part(start, stop, axis=axis):
            return tuple(slice(start, stop) if i == axis else slice(None) for i in range(3))

        core = grid[part(half, half + nodes)]
        grid = core.at[part(nodes - half, nodes)].add(grid[part(0, half)]).at[part(0, order - 1 - half)].add(
            grid[part(half + nodes, None)])
    return grid


def _separable(tensor, weight, slope):
    """``sum_ijk T_ijk x_i y_j z_k`` [N] and its gradient [N, 3] (the slopes in place of one axis's
    weights), one axis at a time: z, then y, then x. ``weight`` and ``slope`` are [N, 3, k];
    ``tensor`` is [N, k, k, k], or [k, k, k] shared by every particle (its z contraction then one
    matrix product)."""
    wx, wy, wz = weight[:, 0], weight[:, 1], weight[:, 2]
    sx, sy, sz = slope[:, 0], slope[:, 1], slope[:, 2]
    if tensor.ndim == 3:
        columns = tensor.reshape(-1, tensor.shape[-1]).T
        along_z, slope_z = ((w @ columns).reshape(-1, *tensor.shape[:2]) for w in (wz, sz))
    else:
        along_z, slope_z = (jnp.sum(tensor * w[:, None, None, :], axis=-1) for w in (wz, sz))
    along_zy = jnp.sum(along_z * wy[:, None, :], axis=-1)
    gradient = jnp.stack([jnp.sum(along_zy * sx, axis=-1),
                          jnp.sum(jnp.sum(along_z * sy[:, None, :], axis=-1) * wx, axis=-1),
                          jnp.sum(jnp.sum(slope_z * wy[:, None, :], axis=-1) * wx, axis=-1)], axis=1)
    return jnp.sum(along_zy * wx, axis=-1), gradient


def _green(k2, split):
    """Ewald's reciprocal Green's function ``4 pi exp(-k^2 r_s^2)/k^2``, with k = 0 left out."""
    return np.where(k2 > 0, 4 * np.pi * np.exp(-k2 * split**2) / np.where(k2 > 0, k2, 1.0), 0.0)


def _window_squared(frequency, order):
    """W(k)^2 = sinc^(2p) of one axis and its alias sum sum_m sinc^(2p)(f + m), f in cycles per node."""
    aliases = sum(np.sinc(frequency + m) ** (2 * order) for m in range(-30, 31))
    return np.sinc(frequency) ** (2 * order), aliases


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
      periodic: the periodic sum of a neutralised system (Ewald) instead of open boundaries.
      order: charge-assignment order p (3: TSC; 5, 7: smoother clouds of p^3 nodes).
      precision: "float64", or "float32" for the whole evaluation (positions, pairs, mesh and
        FFT; results returned in the caller's precision). :func:`for_tolerance` checks the
        float32 structure itself against the float64 exact sum.
      skin: reach of a run's short-range pair list beyond r_c [m]; 0 (no list) for a single
        evaluation. The short-range cells are then r_c + skin wide.
    """

    box: tuple
    spacing: float
    split: float
    cutoff: float
    capacity: int
    periodic: bool = False
    order: int = 3
    precision: str = "float64"
    skin: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "box", tuple(float(x) for x in np.broadcast_to(np.asarray(self.box, float), (3,))))
        for name in ("spacing", "split", "cutoff"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "capacity", int(self.capacity))
        require_in_range("spacing", self.spacing, 0.0, low_open=True)
        require_in_range("split", self.split, 0.0, low_open=True)
        require_in_range("cutoff", self.cutoff, 0.0, low_open=True)
        require_in_range("capacity", self.capacity, 1)
        object.__setattr__(self, "periodic", bool(self.periodic))
        if self.order not in ORDERS:
            raise ValueError(f"order = {self.order!r} is not allowed; allowed: {list(ORDERS)}")
        require_choice("precision", self.precision, PRECISIONS)
        _ = self.pairs  # validates the short-range cells
        require_memory(f"P3M mesh spacing = {self.spacing:.3g} m (FFT grid {self.fft_shape}) with capacity = "
                       f"{self.capacity} per cell", self.memory_estimate(),
                       "ask for a looser tolerance (a coarser mesh) or a smaller box")

    def memory_estimate(self, tile=128):
        """Peak bytes (see :mod:`granjax.runtime.memory`): four float64 copies of the zero-padded FFT grid
        (building the kernel on the host, then density, transform and potential in the evaluation;
        XLA's analysis counts 2.1-2.7 of them) and a tile of targets' 27 x capacity short-range slots."""
        return 4 * math.prod(self.fft_shape) * FLOAT + tile * 27 * self.capacity * 60

    # geometry --------------------------------------------------------------------------------
    @property
    def nodes(self):
        """Mesh nodes per axis. Periodic: a fast FFT length covering the box at no more than the
        spacing. Open: an odd number centred on the box centre, reaching a node past each face.

        Centring matters for thin boxes: particles near the mid-plane then sit near a node plane,
        where the TSC cloud is mirror-symmetric and gives no spurious normal force (particles all
        a quarter cell off a node plane got a coherent z-force 40 % of the in-plane RMS).
        """
        if self.periodic:
            return tuple(_fft_size(int(math.ceil(b / self.spacing - 1e-9))) for b in self.box)
        return tuple(2 * (int(math.ceil(0.5 * b / self.spacing)) + (self.order - 1) // 2) + 1 for b in self.box)

    @property
    def cloud(self):
        """Nodes per particle cloud, p^3."""
        return self.order**3

    @property
    def node_spacing(self):
        """Mesh spacing per axis [m]: ``box / nodes`` when periodic (the mesh tiles the box), h when open."""
        if self.periodic:
            return tuple(b / g for b, g in zip(self.box, self.nodes))
        return (self.spacing,) * 3

    @property
    def fft_shape(self):
        """The FFT grid: the periodic mesh itself, or for open boundaries the zero-padded one in
        which every node separation -(G-1) .. G-1 is represented once."""
        if self.periodic:
            return self.nodes
        return tuple(_fft_size(2 * g - 1) for g in self.nodes)

    @property
    def frequencies(self):
        """Frequencies of the rfft grid per axis, in cycles per node."""
        return [np.fft.fftfreq(p) for p in self.fft_shape[:2]] + [np.fft.rfftfreq(self.fft_shape[2])]

    @cached_property
    def kernel(self):
        """Transform of erf(r/2r_s)/r on the FFT grid, with the cloud's assignment deconvolved [rfft shape]."""
        if self.periodic:
            return self._periodic_kernel()
        axes = [np.where(np.arange(p) < (p + 1) // 2, np.arange(p), np.arange(p) - p) * self.spacing
                for p in self.fft_shape]
        x, y, z = np.meshgrid(*axes, indexing="ij", sparse=True)
        with jax.ensure_compile_time_eval():  # a constant of the structure, also when first asked for under jit
            r = jnp.sqrt(jnp.asarray(x**2 + y**2 + z**2))
            smooth = jnp.where(r > 0, jax.scipy.special.erf(r / (2 * self.split)) / jnp.where(r > 0, r, 1.0),
                               1.0 / (math.sqrt(math.pi) * self.split))
            transform = np.asarray(jnp.fft.rfftn(smooth).real)
        window = [_window_squared(f, self.order)[0] for f in self.frequencies]
        return transform / (window[0][:, None, None] * window[1][None, :, None] * window[2][None, None, :])

    def _periodic_kernel(self):
        """Ewald's reciprocal Green's function 4 pi exp(-k^2 r_s^2)/k^2 (k = 0 left out: the
        neutralising background) per node volume, times Hockney & Eastwood's optimal factor
        ``W^2 / (sum_m W(k + 2 pi m/h)^2)^2`` (eq 8-22 with the aliases kept in the
        denominator only; W = sinc^p per axis)."""
        wave = [2 * np.pi * f / h for f, h in zip(self.frequencies, self.node_spacing)]
        kx, ky, kz = np.meshgrid(*wave, indexing="ij", sparse=True)
        k2 = kx**2 + ky**2 + kz**2
        green = _green(k2, self.split)
        window, aliases = 1.0, 1.0
        for axis, f in enumerate(self.frequencies):
            shape = [1, 1, 1]
            shape[axis] = -1
            squared, alias_sum = _window_squared(f, self.order)
            window, aliases = window * squared.reshape(shape), aliases * alias_sum.reshape(shape)
        return green * window / aliases**2 / math.prod(self.node_spacing)

    @cached_property
    def self_potential(self):
        """Ewald's self energy per unit charge squared, put back as a constant because the mesh
        drops each particle's own cloud: ``psi(0) - 2/(sqrt(pi) 2 r_s)`` with
        ``psi(0) = (1/V) sum_{k != 0} 4 pi exp(-k^2 r_s^2)/k^2`` (its images and the background's
        share). Zero for open boundaries."""
        if not self.periodic:
            return 0.0
        reach = [int(math.ceil(7.0 / self.split * b / (2 * np.pi))) for b in self.box]
        wave = [2 * np.pi * np.arange(-m, m + 1) / b for m, b in zip(reach, self.box)]
        kx, ky, kz = np.meshgrid(*wave, indexing="ij", sparse=True)
        k2 = kx**2 + ky**2 + kz**2
        psi = np.sum(_green(k2, self.split))
        return float(psi / math.prod(self.box) - 1.0 / (math.sqrt(math.pi) * self.split))

    @cached_property
    def self_kernel(self):
        """[p]^3 mesh interaction between two nodes of one particle's cloud, by their offset
        0 .. p-1 along each axis (even along each: see :func:`_autocorrelation`)."""
        with jax.ensure_compile_time_eval():
            local = np.asarray(jnp.fft.irfftn(jnp.asarray(self.kernel), s=self.fft_shape))
        offsets = np.arange(self.order)
        return local[np.ix_(offsets, offsets, offsets)]

    # short range ------------------------------------------------------------------------------
    @cached_property
    def pairs(self):
        """The exact short-range part: erfc(r/2r_s)/r over pairs closer than r_c."""
        return ScreenedPairs(self.box, self.split, self.cutoff, self.capacity, self.periodic, self.skin)

    @property
    def cells(self):
        """Short-range linked cells per axis."""
        return self.pairs.cells

    def cell_table(self, positions):
        """The short-range cell table and the fullest count (:meth:`ScreenedPairs.cell_table`)."""
        return self.pairs.cell_table(positions)

    # long range -------------------------------------------------------------------------------
    def _mesh(self, positions, charges, strength):
        """Mesh forces [N, 3] and potentials [N] of the smooth erf part (self term removed),
        particles taken in mesh order on a mesh of ``_SORTED_MESH_POINTS`` or more nodes.

        The clouds' scatter and gather touch the grid where the particles are; in the run's own
        order (random in space) they miss the caches once the grid outgrows them. Sorted by
        node, one evaluation at N = 1e5 (one core, AVX2) took 245 against 327 ms at 1e-3 (160^3),
        185 against 235 ms at 1e-2 and 0.69-0.81 against 1.2 s at 1e-4 (order 7, 200^3); at
        N = 1e4 (75^3) and below the sort gains nothing.
        """
        if math.prod(self.fft_shape) < _SORTED_MESH_POINTS:
            return self._mesh_in_order(positions, charges, strength)
        with jax.named_scope("mesh_order"):
            node = jnp.clip(jnp.floor(self._node_coordinates(positions)).astype(jnp.int32), 0,
                            jnp.asarray(self.fft_shape) - 1)
            order = jnp.argsort((node[:, 0] * self.fft_shape[1] + node[:, 1]) * self.fft_shape[2] + node[:, 2])
        force, potential = self._mesh_in_order(positions[order], charges[order], strength)
        with jax.named_scope("mesh_order"):
            return jnp.zeros_like(force).at[order].set(force), jnp.zeros_like(potential).at[order].set(potential)

    def _node_coordinates(self, positions):
        """Positions [N, 3] in node units: node j at j when periodic, the centre node at the box centre when open."""
        h = jnp.asarray(self.node_spacing, positions.dtype)
        if self.periodic:
            return positions / h
        return ((positions - 0.5 * jnp.asarray(self.box, positions.dtype)) / h
                + jnp.asarray([(g - 1) // 2 for g in self.nodes], positions.dtype))

    def _mesh_in_order(self, positions, charges, strength):
        """:meth:`_mesh` with the particles in the order given.

        Each particle's cloud is one p x p x p window of the grid: scattered and gathered as a
        block at its corner node (on a grid padded by p - 1 nodes when periodic, folded back
        after the scatter and wrapped before the gather), and contracted one axis at a time.
        """
        dtype = positions.dtype
        h = jnp.asarray(self.node_spacing, dtype)
        half = (self.order - 1) // 2
        window = (self.order,) * 3
        with jax.named_scope("weights"):
            u = self._node_coordinates(positions)
            nearest = jnp.round(u).astype(jnp.int32)
            delta = u - nearest
            # node j of the cloud sits at x = nearest + j: its weight is W(delta - j), d/dx W'(delta - j)/h
            weight, slope = _assignment(delta, self.order)  # [N, axis, stencil]
            slope = slope / h[:, None]
            # the window's corner: node nearest - half, at padded index nearest (periodic) -- the
            # padding holds the half nodes on either side of the mesh
            corner = jnp.mod(nearest, jnp.asarray(self.nodes)) if self.periodic else nearest - half
        with jax.named_scope("assignment"):
            wx, wy, wz = weight[:, 0], weight[:, 1], weight[:, 2]
            cloud = (charges[:, None, None, None] * wx[:, :, None, None] * wy[:, None, :, None] * wz[:, None, None, :])
            if self.periodic:
                grid = lax.scatter_add(jnp.zeros(tuple(g + self.order - 1 for g in self.nodes), dtype), corner, cloud,
                                       _SCATTER_WINDOW, mode=_IN_BOUNDS)
                density = _fold(grid, half, self.order)
            else:
                density = lax.scatter_add(jnp.zeros(self.fft_shape, dtype), corner, cloud, _SCATTER_WINDOW,
                                          mode="clip")
        with jax.named_scope("fft"):
            potential_grid = jnp.fft.irfftn(jnp.fft.rfftn(density) * jnp.asarray(self.kernel, dtype), s=self.fft_shape)
        with jax.named_scope("interpolation"):
            if self.periodic:
                potential_grid = jnp.pad(potential_grid, [(half, self.order - 1 - half)] * 3, mode="wrap")
            at_cloud = lax.gather(potential_grid, corner, _GATHER_WINDOW, slice_sizes=window,
                                  mode=_IN_BOUNDS if self.periodic else "clip")
            interpolated, field = _separable(at_cloud, weight, slope)
        # a particle's own cloud acts on it through the mesh (a position-dependent self-force and
        # self-energy, ~0.3 % of 1/r_s^2 at r_s = h for TSC: as large as the pair force at 8 r_s);
        # removed exactly. Its energy c^T S c = sum_o S(o) A_x(o_x) A_y(o_y) A_z(o_z) goes through the
        # separable autocorrelations A(o) = sum_j w_j w_(j+o) of the cloud weights: O(p^3) per
        # particle where the [p^3, p^3] product cost O(p^6) (26 ms of 125 at order 5, N = 5832),
        # folded onto o >= 0 by symmetry (p^3 offsets, not (2p-1)^3)
        with jax.named_scope("self_terms"):
            own, own_slope = _autocorrelation(weight, slope)  # [N, axis, p]
            self_energy, self_gradient = _separable(jnp.asarray(self.self_kernel, dtype), own, own_slope)
            field = field - 0.5 * charges[:, None] * self_gradient
            interpolated = interpolated - charges * self_energy
        if self.periodic:
            # Ewald's self and background terms: -alpha/sqrt(pi) sum c^2 - pi Q^2/(2 V alpha^2)
            # with alpha = 1/(2 r_s), shared out per particle (the energy is half the sum)
            background = 4.0 * math.pi * self.split**2 / math.prod(self.box) * jnp.sum(charges)
            interpolated = interpolated + charges * self.self_potential - background
        return strength * charges[:, None] * field, -strength * charges * interpolated

    def __call__(self, positions, charges, strength, neighbours=None):
        """Forces [N, 3], per-particle potentials [N] (energy = sum/2) and the cell overflow flag;
        with ``neighbours`` (a :class:`~granjax.forces.screened.PairList`'s partners valid at
        ``positions``) the short range reads those instead of the cells."""
        return in_precision(lambda *args: self._evaluate(*args, neighbours), self.precision, positions, charges,
                            strength)

    def _evaluate(self, positions, charges, strength, neighbours=None):
        with jax.named_scope("short_range"):
            short_force, short_potential, overflow = self.pairs(positions, charges, strength, neighbours)
        mesh_force, mesh_potential = self._mesh(positions, charges, strength)
        return short_force + mesh_force, short_potential + mesh_potential, overflow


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
# Periodic boxes (order p, a, kappa, error): charge assignment of order 5 and 7 with the optimal
# influence function, the worse relative RMS force error of two hard-sphere gases at nu = 0.076
# (N = 1000 and 5832, like and mixed charges, 3 .. 12 cells per axis) against the Ewald sum
# (benchmarks/p3m_periodic.py; benchmarks/results/p3m_periodic_settings.json). TSC reached only
# 6e-3 at a = 1 and 8e-4 at a = 3: its mesh error falls like a^-2, order 5's like a^-4.5. The
# first row is the worst over N = 1000, 5832 and 1e4 at the spacings the cost model picks
# (15 .. 30 cells per axis): (5, 0.75, 4) listed 5.4e-3
# from 3 .. 12 cells and reached 1.4e-2 there, so a tolerance of 1e-2 fell through to 1e-3 work.
PERIODIC_SETTINGS = (
    (5, 0.9, 4.5, 4.0e-3),
    (5, 1.0, 5.0, 9.6e-4),
    (5, 1.0, 6.0, 3.0e-4),
    (5, 1.25, 6.0, 1.2e-4),
    (7, 1.0, 6.0, 5.2e-5),
    (7, 1.25, 7.0, 3.0e-5),
)
# seconds per short-range slot (27 N capacity), per point of the open padded FFT grid (assignment
# and interpolation included), per point of the periodic grid (both transforms) and per cloud
# node of a particle (periodic assignment and interpolation): non-negative least squares over
# 96 structures, the four cheapest of every setting at N = 5832 and 1e4, periodic gas and open
# cube, on the 2-core AVX2 host of issue 16 (benchmarks/p3m_cost_model.py; the slot constant
# from the open fit, held for the periodic one). Per setting, the structure these pick ran on
# average 1.09x and 1.16x the fastest measured in two runs (worst 1.41x, 1.54x); the constants
# before (15, 60, 16, 13 ns, fitted on an AVX-512 host before the 1/sqrt and window changes),
# 1.14x and 1.20x (worst 1.66x, 1.91x). A refit on the second run alone moved the FFT constant
# from 46 to 13 ns: the machine's ±30 % drift bounds what such a fit can tell
_PAIR_SECONDS = 7.9e-9
_MESH_SECONDS = 27e-9
_FFT_SECONDS = 46e-9
_CLOUD_SECONDS = 18e-9
_MAX_MESH_POINTS = 2**25
_SORTED_MESH_POINTS = 2**20  # ~100^3: 8 MB of float64 grid, past this host's caches (see P3M._mesh)


def _modelled_seconds(structure, n):
    pairs = _PAIR_SECONDS * 27 * n * structure.capacity
    points = math.prod(structure.fft_shape)
    if structure.periodic:
        return pairs + _FFT_SECONDS * points + _CLOUD_SECONDS * n * structure.cloud
    return pairs + _MESH_SECONDS * points


def _trials(box, split_ratio, cutoff_ratio, periodic, order, precision):
    """P3M structures (capacity 1) over a range of spacings: open boxes by mesh divisions of the
    longest edge; periodic ones by short-range cells per axis of the shortest, from 3 up."""
    if periodic:
        for cells in range(3, 257):
            cutoff = min(box) / cells * (1 - 1e-9)
            split = cutoff / cutoff_ratio
            yield P3M(box, split / split_ratio, split, cutoff, capacity=1, periodic=True, order=order,
                      precision=precision)
        return
    for divisions in np.unique(np.geomspace(4, 1024, 40).astype(int)):
        h = max(box) / divisions
        yield P3M(box, h, split_ratio * h, cutoff_ratio * split_ratio * h, capacity=1, precision=precision)


def candidates(positions, box, split_ratio, cutoff_ratio, *, periodic=False, order=3, precision="float64"):
    """P3M structures with ``a = split_ratio`` and ``kappa = cutoff_ratio`` for a range of spacings h,
    as (modelled seconds, structure) from cheap to dear: pair work ``27 N capacity`` against mesh
    work (FFT points and, periodic, cloud nodes), each with the capacity these positions need."""
    positions = np.asarray(positions, dtype=float)
    found = []
    for trial in _trials(tuple(box), split_ratio, cutoff_ratio, periodic, order, precision):
        if math.prod(trial.fft_shape) > _MAX_MESH_POINTS:
            break
        try:
            structure = dataclasses.replace(trial, capacity=trial.pairs.occupancy(positions))
        except MemoryLimitError:
            # a coarse mesh whose short-range cells hold the whole system (a wide ring of 1e5
            # asked for 20.7 GB): no candidate, where it used to end the search
            continue
        found.append((_modelled_seconds(structure, len(positions)), structure))
    return sorted(found, key=lambda c: c[0])


def cheapest(positions, box, split_ratio, cutoff_ratio, *, periodic=False, order=3):
    """The structure of :func:`candidates` with the smallest modelled time."""
    return candidates(positions, box, split_ratio, cutoff_ratio, periodic=periodic, order=order)[0][1]


def _targets(n, samples, seed):
    return np.sort(np.random.default_rng(seed).choice(n, min(samples, n), replace=False))


def exact_on(targets, positions, charges, strength, *, box, periodic):
    """The exact forces [M, 3] on ``targets``: the open direct sum, or the Ewald sum when periodic."""
    if periodic:
        from granjax.forces.ewald import ewald_on

        return np.asarray(ewald_on(jnp.asarray(targets), positions, charges, strength, box=box))
    from granjax.forces.direct import direct_on

    return np.asarray(direct_on(jnp.asarray(targets), positions, charges, strength))


def sampled_error(structure, positions, charges, strength, samples=1024, seed=0, exact=None):
    """Relative RMS force error of ``structure``: the RMS error against the exact sum (open direct
    or periodic Ewald, :func:`exact_on`) on ``samples`` random targets over the RMS of its own
    forces on all targets. ``exact`` passes those reference forces when already known.

    The denominator uses every particle because the RMS force is dominated by the few particles
    with a close partner (exact in P3M's short range): a sample that misses them overstated the
    error 2.8x in a ring of 1e4 particles (2.5e-3 against 9.1e-4 over all targets).
    """
    targets = _targets(len(positions), samples, seed)
    force = np.asarray(compiled(structure)(jnp.asarray(positions), jnp.asarray(charges), strength)[0])
    if exact is None:
        exact = exact_on(targets, positions, charges, strength, box=structure.box, periodic=structure.periodic)
    return float(np.sqrt(np.mean(np.sum((force[targets] - exact) ** 2, axis=1)) / np.mean(np.sum(force**2, axis=1))))


def _tolerance_pool(positions, box, tolerance, periodic, precision):
    """The (modelled seconds, structure) candidates :func:`for_tolerance` checks, cheapest first."""
    settings = PERIODIC_SETTINGS if periodic else tuple((3, *row) for row in SETTINGS)
    # tabulated errors are the worst of many configurations: settings up to 3x the tolerance are
    # tried too (the check decides), which at N = 1e5 in the open gas halved the time at 1e-3
    # (0.64 s at 4.9e-4 against 1.08 s at 1.8e-4, a 5x overshoot)
    first = next((k for k, row in enumerate(settings) if row[-1] <= 3.0 * tolerance), len(settings) - 1)
    return sorted((c for order, a, kappa, _ in settings[first:]
                   for c in candidates(positions, box, a, kappa, periodic=periodic, order=order,
                                       precision=precision)[:3]),
                  key=lambda c: c[0])


def modelled_seconds(positions, box, tolerance, *, periodic=False, precision="float64"):
    """Modelled seconds of one P3M evaluation at ``tolerance`` on ``positions``: the cost model's
    time of the first structure :func:`for_tolerance` tries (a lower bound of the one it accepts;
    no force is evaluated)."""
    require_in_range("tolerance", tolerance, P3M_REACHABLE_TOLERANCE, 1.0)
    box = tuple(float(x) for x in np.broadcast_to(np.asarray(box, float), (3,)))
    return _tolerance_pool(np.asarray(positions, dtype=float), box, tolerance, periodic, precision)[0][0]


def for_tolerance(positions, charges, strength, *, box, tolerance, periodic=False, checks=None, precision="float64"):
    """(structure, measured error): the cheapest P3M found to meet ``tolerance`` on the RMS force error.

    Candidates are the three cheapest spacings of every setting (:data:`SETTINGS`, or
    :data:`PERIODIC_SETTINGS` with its assignment orders) from the first whose tabulated error
    is within 3x the tolerance on, tried in order of modelled time; each is checked against the
    exact sum (direct, or Ewald when periodic) on 1024 random targets and accepted when the
    sampled error is at most 0.7 of the tolerance (the margin covers the sampling scatter of
    the RMS and configurations less favourable than the one checked as particles move). Trying
    other spacings and not only finer settings matters in thin boxes: in a ring 1 mm thick the
    normal force error was 2.4e-3 at h = 0.8 mm and 4e-4 at h = 1.1 mm or 0.6 mm. ``checks`` caps
    how many candidates are checked (default: all of them; in the thesis ring at N = 1000 the
    eight cheapest all missed 1e-3, at 7.6e-4 against the 7e-4 needed, and a finer setting met
    it). ``precision="float32"`` evaluates in float32 (checked as such).
    """
    require_in_range("tolerance", tolerance, P3M_REACHABLE_TOLERANCE, 1.0)
    box = tuple(float(x) for x in np.broadcast_to(np.asarray(box, float), (3,)))
    pool = _tolerance_pool(positions, box, tolerance, periodic, precision)
    exact = exact_on(_targets(len(positions), 1024, 0), positions, charges, strength, box=box, periodic=periodic)
    best = None
    pool = pool if checks is None else pool[:checks]
    for _, structure in pool:
        error = sampled_error(structure, positions, charges, strength, exact=exact)
        if error <= 0.7 * tolerance:
            return structure, error
        best = error if best is None else min(best, error)
    raise ValueError(f"tolerance = {tolerance:g} cannot be reached by P3M on this configuration: the best of {len(pool)} "
                     f"candidates gave a relative RMS force error of {best:.2g} (needs <= {0.7 * tolerance:g}); "
                     f"allowed: tolerances above ~{best / 0.7:.2g}")


@dataclass(frozen=True)
class P3MTerm(ScreenedTerm):
    """P3M as a run's long-range term (scene ``method = "p3m"``); ``structure`` is a :class:`P3M`
    whose short-range cell capacity grows when a cell overflows, with a skin of ``settings.skin``
    r_c (less where a periodic box has no room), so that a run keeps its short-range pair list."""

    Settings = P3MSettings

    structure_type = P3M

    @classmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        """The structure :func:`for_tolerance` picks for ``settings.tolerance`` on the first
        member's positions, with 1.5x the fullest short-range cell of any member as capacity."""
        positions = np.asarray(positions, dtype=float)
        structure, _ = for_tolerance(positions[0], charges, 1.0, box=box, tolerance=settings.tolerance,
                                     periodic=periodic, precision=settings.precision)
        return cls.for_structure(structure, settings, positions, periodic)


compiled = compiled_cache(8)  # each holds its mesh kernel (134 MB for the N = 1e5 ring): keep few
kept = KeptTerms()  # the public p3m's terms, per shapes, charges and tolerance


def p3m(positions, charges, strength, *, box, tolerance=1e-3, periodic=False, precision="float64"):
    """Long-range forces [N, 3] meeting a relative RMS force error ``tolerance``.

    ``phi_ij = -k c_i c_j / r`` (k = ``strength`` > 0 attracts); positions in [0, box).
    ``periodic=False``: open or wall-bounded boxes (no images). ``periodic=True``: the periodic
    sum of the system with a uniform neutralising background (Ewald's, as
    :func:`granjax.forces.pme`), checked against the Ewald sum on sampled targets.
    ``precision="float32"`` evaluates in float32, checked against the same tolerance.

    The parameters are chosen and their error checked on the first call for these charges,
    this N, box, tolerance and precision; later calls with the same ones keep them (and their
    compiled evaluation), as a run keeps them from step to step, choosing again only when a
    short-range cell or pair list overflows. ``granjax.forces.p3m.kept.clear()`` (an attribute of this function) makes the next call
    choose and check afresh.
    """
    from granjax.forces.direct import _check

    _check(positions, charges, box, periodic)
    positions = np.asarray(positions, dtype=float)
    charges = np.asarray(charges, dtype=float)
    key = (len(positions), tuple(np.broadcast_to(np.asarray(box, dtype=float), (3,)).tolist()), float(tolerance),
           bool(periodic), precision, hashlib.sha1(charges.tobytes()).hexdigest())

    def build():
        structure = for_tolerance(positions, charges, strength, box=box, tolerance=tolerance, periodic=periodic,
                                  precision=precision)[0]
        return P3MTerm.for_structure(structure, P3MSettings(), positions[None], periodic)

    return kept.evaluate(key, build, positions, charges, strength)[0]

p3m.kept = kept  # p3m.kept.clear() makes the next call build afresh
