"""The true periodic sum: Ewald splitting, real space through linked cells, smooth PME for the rest.

For a periodic system of charges with a uniform neutralising background (the k = 0 term left
out, "tinfoil" boundary), the potential energy splits into a real-space sum of
``-k c_i c_j erfc(alpha r)/r`` and a reciprocal-space sum (Ewald 1921; Essmann et al. 1995):

* the real-space pairs closer than r_c go through a linked-cell table
  (:class:`granjax.forces.screened.ScreenedPairs`, no pair lost: a full cell raises the
  overflow flag), at ``alpha r_c = 3.5`` (erfc(3.5) = 7e-7, the truncation the minimum-image
  sum at r = L/2 had before: an O(N^2) sum that made PME slower than the direct sum);
* the reciprocal sum by smooth PME: jax-md's order-4 B-spline charge assignment, an FFT, and
  the influence function ``exp(-pi^2 m^2/alpha^2)/(2 pi V m^2) |b(m)|^2`` (Essmann eq 4.7) built
  once on the host in numpy; forces and potentials are its exact gradients (jax.grad).

The mesh follows alpha: ``20 x (cells per axis)`` points per axis keeps alpha h = 0.175;
tests/test_pme.py measures the force error against an independent numpy Ewald sum
(``refinement = 2`` halves h for a reference ~10x more accurate). The cells per axis trade the
O(N^2/cells^3) pairs against the O(cells^3) mesh; :meth:`PME.for_positions` picks them from a
cost model measured on a 2-core CPU, keeping at least 12 particles per cell (the mesh's error
grows as the real space holds fewer). Exponent s = 1 only; float64 only.
"""

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property

import jax
import jax.numpy as jnp
import numpy as np

from granjax._jax_md import electrostatics
from granjax._validation import require_in_range
from granjax.forces.direct import _check
from granjax.forces.kernel import KeptTerms, compiled_cache
from granjax.forces.screened import ScreenedPairs
from granjax.forces.term import ScreenedTerm
from granjax.registry import PMESettings
from granjax.runtime.memory import FLOAT, MemoryLimitError, require_memory

# alpha r_c: the real-space pair terms beyond r_c are below erfc(3.5) ~ 7e-7 of a pair's 1/r
REACH = 3.5
# mesh points per axis for each short-range cell: alpha h = REACH / POINTS_PER_CELL = 0.175
POINTS_PER_CELL = 20
# the order-4 cardinal B-spline at its nodes 1, 2, 3 (the interpolation Essmann's b(m) inverts)
_SPLINE_NODES = np.array([1.0, 4.0, 1.0]) / 6.0
# cost model (this 2-core AVX2 CPU, N = 5832 and 1e4, gas at nu = 0.076): seconds per
# short-range slot (27 x capacity per particle) and per mesh point (assignment, both FFTs,
# gradient); measured 6.4-12 ns and 38-58 ns as the machine's load varied
_SLOT_SECONDS = 8e-9
_POINT_SECONDS = 45e-9
# at 20 points per cell the mesh's error relative to the force grows as the real space holds
# fewer neighbours: measured against Ewald (gas at nu = 0.076, mixed charges) it is a function of
# the particles per short-range cell, 3.7e-5 at 200, 6e-5 at 27 .. 46, 9.4e-5 at 11, 1.4e-4 at
# 5.8, 1.8e-4 at 3.4 (N = 1e3 .. 1e5, 3 .. 14 cells); at least 12 keeps it within 1e-4, the
# accuracy of the minimum-image real space this module had before (6e-5 .. 9e-5)
_MIN_PER_CELL = 12


def _spline_factor(points):
    """|b(m)|^2 per axis for m = 0 .. points-1 (Essmann eq 4.7): the B-spline's transform, inverted."""
    frequency = np.fft.fftfreq(points)
    denominator = sum(node * np.exp(2j * np.pi * frequency * k) for k, node in enumerate(_SPLINE_NODES))
    return 1.0 / np.abs(denominator) ** 2


@dataclass(frozen=True)
class PME:
    """Static description of one Ewald/PME evaluation (hashable: it fixes compiled shapes).

    Attributes:
      box: edge lengths [m] of a cubic periodic box; positions lie in [0, box).
      cells: short-range cells per axis (at least 3); r_c = L / cells, alpha = 3.5 / r_c.
      capacity: particle slots per short-range cell.
      refinement: mesh points per axis relative to the default ``20 x cells`` (1 .. 8).
      skin: reach of a run's real-space pair list beyond r_c [m]; 0 (no list) for a single
        evaluation. The real-space cells are then r_c + skin wide.
    """

    box: tuple
    cells: int
    capacity: int
    refinement: int = 1
    skin: float = 0.0

    def __post_init__(self):
        box = tuple(float(x) for x in np.broadcast_to(np.asarray(self.box, float), (3,)))
        if not np.allclose(box, box[0]):
            raise ValueError(f"pme: box = {list(box)} must be cubic (one side length)")
        object.__setattr__(self, "box", box)
        for name in ("cells", "capacity", "refinement"):
            object.__setattr__(self, name, int(getattr(self, name)))
        require_in_range("cells", self.cells, 3)
        require_in_range("capacity", self.capacity, 1)
        require_in_range("refinement", self.refinement, 1, 8)
        require_memory(f"PME with cells = {self.cells} (mesh {self.points}^3) and capacity = {self.capacity}",
                       self.memory_estimate(), "use fewer cells per axis or a lower refinement")

    @property
    def side(self):
        return self.box[0]

    @property
    def cutoff(self):
        """Real-space cut-off r_c [m] (just inside L / cells, so that the cells are r_c wide)."""
        return self.side / self.cells * (1.0 - 1e-9)

    @property
    def alpha(self):
        """Ewald's splitting parameter alpha [1/m]."""
        return REACH / self.cutoff

    @property
    def points(self):
        """Mesh points per axis."""
        return POINTS_PER_CELL * self.cells * self.refinement

    def memory_estimate(self, tile=128):
        """Peak bytes: ~six float64 copies of the mesh (charges, its transform, the influence
        function and their gradients) and a tile of targets' 27 x capacity short-range slots."""
        return 6 * self.points**3 * FLOAT + tile * 27 * self.capacity * 60

    @property
    def pairs(self):
        """The real-space sum (:class:`ScreenedPairs`, Gaussian split r_s = 1/(2 alpha))."""
        return ScreenedPairs(self.box, 0.5 / self.alpha, self.cutoff, self.capacity, periodic=True, skin=self.skin)

    @cached_property
    def influence(self):
        """The reciprocal energy's weight per rfft mesh point [1/m] (numpy): ``E = sum w |S(m)|^2``,
        Essmann's exp(-pi^2 m^2/alpha^2)/(2 pi V m^2) |b(m)|^2, m = 0 left out, doubled where the
        rfft's half space stands for m and -m.

        Built here and not inside the traced function: jax's in-graph ``fftfreq`` under
        granjax's fast-math flags gave m_0 = -2.8e-17 instead of 0 on a 48-point mesh, and its
        1/m^2 weight of 5e26 made the energy 6e31 (measured; power-of-two meshes came out exact).
        """
        n, side = self.points, self.side
        axes = [np.fft.fftfreq(n) * n / side, np.fft.fftfreq(n) * n / side, np.fft.rfftfreq(n) * n / side]
        mx, my, mz = np.meshgrid(*axes, indexing="ij", sparse=True)
        m2 = mx**2 + my**2 + mz**2
        spline = _spline_factor(n)
        b = spline[:, None, None] * spline[None, :, None] * spline[None, None, : n // 2 + 1]
        weight = np.exp(-(np.pi**2) * m2 / self.alpha**2) / (2.0 * np.pi * side**3 * np.where(m2 > 0, m2, 1.0)) * b
        weight[0, 0, 0] = 0.0
        halves = np.full(n // 2 + 1, 2.0)
        halves[0] = 1.0
        if n % 2 == 0:
            halves[-1] = 1.0
        return weight * halves

    def _reciprocal_energy(self, positions, charges):
        """Sum over m of the influence times |S(m)|^2, S the transform of the B-spline-assigned
        charges [Gaussian units, C^2/m]."""
        mesh = electrostatics.map_charges_to_grid(positions, charges, jnp.asarray(1.0 / self.side, positions.dtype),
                                                  np.array((self.points,) * 3), False)
        return _mesh_energy(mesh, jnp.asarray(self.influence, positions.dtype))

    def __call__(self, positions, charges, strength, neighbours=None):
        """Forces [N, 3], per-particle potentials [N] (energy = sum/2) and the cell overflow flag;
        with ``neighbours`` (a :class:`~granjax.forces.screened.PairList`'s partners valid at
        ``positions``) the real space reads those instead of the cells."""
        real_force, real_potential, overflow = self.pairs(positions, charges, strength, neighbours)
        # jax-md's Gaussian units (like charges repel): ours is -k times them; the energy is
        # quadratic in the charges, so c_i dE/dc_i are potentials whose half-sum is E
        energy = jax.grad(lambda x, c: -strength * self._reciprocal_energy(x, c), argnums=(0, 1))
        position_gradient, charge_gradient = energy(positions, charges)
        total = jnp.sum(charges)
        self_potential = 2.0 * strength * self.alpha / math.sqrt(math.pi) * charges**2
        background = strength * math.pi * total * charges / (self.side**3 * self.alpha**2)
        potentials = real_potential + charges * charge_gradient + self_potential + background
        return real_force - position_gradient, potentials, overflow

    # choice ------------------------------------------------------------------------------------
    def modelled_seconds(self, n):
        """Modelled seconds per evaluation for N = ``n`` particles."""
        return _SLOT_SECONDS * 27 * n * self.capacity + _POINT_SECONDS * self.points**3

    @classmethod
    def for_positions(cls, positions, box, *, refinement=1, cells=None):
        """The structure of least modelled time for host ``positions`` [N, 3], of 3 cells per
        axis up to N/12 particles per cell (or with the given ``cells``), with the capacity
        their fullest short-range cell needs."""
        positions = np.asarray(positions, dtype=float)
        most = max(3, int((len(positions) / _MIN_PER_CELL) ** (1 / 3)))
        options = [cells] if cells is not None else range(3, most + 1)
        best = None
        for count in options:
            try:
                trial = cls(box, count, 1, refinement)
                structure = dataclasses.replace(trial, capacity=trial.pairs.occupancy(positions))
            except MemoryLimitError:
                if cells is not None:
                    raise
                continue  # a mesh too fine, or a cell table holding the whole system
            if best is None or structure.modelled_seconds(len(positions)) < best.modelled_seconds(len(positions)):
                best = structure
        return best


@jax.custom_vjp
def _mesh_energy(mesh, influence):
    """``sum w |rfftn(mesh)|^2`` for the half-space weights w (:attr:`PME.influence`)."""
    return _mesh_energy_forward(mesh, influence)[0]


def _mesh_energy_forward(mesh, influence):
    transform = jnp.fft.rfftn(mesh)
    return jnp.sum(influence * (transform.real**2 + transform.imag**2)), (transform, influence)


def _mesh_energy_backward(residuals, cotangent):
    # dE/dQ = 2 G^3 ifftn(W S), W the full-space weight (w without the rfft's doubling): one
    # inverse transform, where jax's transpose of rfftn cost 3x a transform (42 against 12 ms, 120^3)
    transform, influence = residuals
    points = transform.shape[0]
    undouble = np.ones(transform.shape[-1])
    undouble[1:(points + 1) // 2] = 0.5
    gradient = 2.0 * points**3 * jnp.fft.irfftn(influence * undouble * transform, s=(points,) * 3)
    return cotangent * gradient, None


_mesh_energy.defvjp(_mesh_energy_forward, _mesh_energy_backward)


compiled = compiled_cache(8)
kept = KeptTerms()  # the public pme's terms, per shapes and settings


def pme_sum(positions, charges, strength, *, box, refinement=1, cells=None):
    """(forces [N, 3], total potential energy [J]) of the neutralised periodic 1/r sum, for host
    positions in [0, box) (the structure is chosen for them; jit :class:`PME` itself to trace)."""
    positions = np.asarray(positions, dtype=float)
    key = (len(positions), tuple(np.broadcast_to(np.asarray(box, dtype=float), (3,)).tolist()), refinement, cells)
    return kept.evaluate(key, lambda: PMETerm.for_structure(PME.for_positions(positions, box, refinement=refinement,
                                                                              cells=cells),
                                                            PMESettings(), positions[None], periodic=True),
                         positions, charges, strength)


def pme(positions, charges, strength, *, box, refinement=1, cells=None):
    """Forces [N, 3] of the neutralised periodic 1/r sum (Ewald/PME); positions in [0, box)."""
    _check(positions, charges, box, True)
    return pme_sum(positions, charges, strength, box=box, refinement=refinement, cells=cells)[0]


@dataclass(frozen=True)
class PMETerm(ScreenedTerm):
    """The neutralised periodic sum as a run's long-range term (scene ``method = "pme"``);
    ``structure`` is a :class:`PME` whose short-range cell capacity grows when a cell overflows,
    with a skin of ``settings.skin`` r_c (less where the box has no room), so that a run keeps
    its real-space pair list."""

    Settings = PMESettings

    structure_type = PME

    @classmethod
    def for_run(cls, settings, *, box, periodic, positions, charges, radius):
        """The structure :meth:`PME.for_positions` picks on the first member's positions, with
        1.5x the fullest short-range cell of any member as capacity."""
        if not periodic:
            raise ValueError("long_range.method = 'pme' needs a periodic boundary")
        positions = np.asarray(positions, dtype=float)
        return cls.for_structure(PME.for_positions(positions[0], box), settings, positions, periodic=True)

pme.kept = kept  # pme.kept.clear() makes the next call build afresh
