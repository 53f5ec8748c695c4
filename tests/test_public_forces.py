"""The public force functions run compiled: a second call with the same shapes compiles nothing
and gives the forces a fresh evaluation gives, also when the particles have moved or clumped."""

import numpy as np
import pytest
from jax import monitoring

from granjax import forces
from tests.reference import hard_sphere_gas, numpy_ewald, numpy_forces, rel_rms

STRENGTH = -1.0e-3
NUMBER = 343

_compiles = []
monitoring.register_event_duration_secs_listener(
    lambda name, seconds, **_: _compiles.append(name) if name == "/jax/core/compile/backend_compile_duration" else None)

CALLS = {
    "direct": (lambda x, q, side: forces.direct(x, q, STRENGTH, box=side, periodic=True), None),
    "hlc": (lambda x, q, side: forces.hlc(x, q, STRENGTH, box=side, periodic=True), forces.hlc.kept),
    "pme": (lambda x, q, side: forces.pme(x, q, STRENGTH, box=side), forces.pme.kept),
    "p3m": (lambda x, q, side: forces.p3m(x, q, STRENGTH, box=side, periodic=True, tolerance=1e-3), forces.p3m.kept),
}


def compiles_during(call):
    """(result, number of XLA compilations while ``call()`` ran)."""
    before = len(_compiles)
    result = np.asarray(call())
    return result, len(_compiles) - before


def moved(positions, side, scale, seed):
    rng = np.random.default_rng(seed)
    return np.mod(positions + rng.normal(scale=scale, size=positions.shape), side)


@pytest.mark.parametrize("method", CALLS)
def test_second_call_with_same_shapes_compiles_nothing(method):
    call, kept = CALLS[method]
    positions, side = hard_sphere_gas(NUMBER, seed=5)
    charges = np.ones(NUMBER)
    call(positions, charges, side)
    # moved by 1e-3 of a radius, as between two steps of a run: the kept term is reused as is
    later = moved(positions, side, 5e-7, seed=1)
    force, compiles = compiles_during(lambda: call(later, charges, side))
    assert compiles == 0
    if kept is not None:
        kept.clear()
    fresh = np.asarray(call(later, charges, side))
    # the kept term and a fresh one evaluate the same sum; P3M's refreshed list gives the same pairs
    assert rel_rms(force, fresh) < 1e-12


def test_kept_terms_rebuild_when_the_particles_clump():
    """A third of the gas pulled into a clump overflows the kept cells; the call builds again
    rather than dropping pairs: HLC stays at its own fresh answer, P3M within its tolerance of Ewald."""
    positions, side = hard_sphere_gas(NUMBER, seed=5)
    charges = np.ones(NUMBER)
    rng = np.random.default_rng(2)
    clumped = positions.copy()
    clump = rng.choice(NUMBER, NUMBER // 3, replace=False)
    clumped[clump] = np.mod(0.5 * side + rng.normal(scale=0.05 * side, size=(len(clump), 3)), side)
    forces.hlc.kept.clear()
    forces.hlc(positions, charges, STRENGTH, box=side, periodic=True)
    (uniform,) = forces.hlc.kept.terms()
    kept_hlc = np.asarray(forces.hlc(clumped, charges, STRENGTH, box=side, periodic=True))
    (rebuilt,) = forces.hlc.kept.terms()
    assert rebuilt.capacity > uniform.capacity
    forces.hlc.kept.clear()
    assert rel_rms(kept_hlc, forces.hlc(clumped, charges, STRENGTH, box=side, periodic=True)) < 1e-12

    forces.p3m.kept.clear()
    forces.p3m(positions, charges, STRENGTH, box=side, periodic=True, tolerance=1e-3)
    (uniform,) = forces.p3m.kept.terms()
    kept_p3m = forces.p3m(clumped, charges, STRENGTH, box=side, periodic=True, tolerance=1e-3)
    (rebuilt,) = forces.p3m.kept.terms()
    assert rebuilt.capacity > uniform.capacity
    ewald, _ = numpy_ewald(clumped, charges, STRENGTH, side, alpha=6.0 / side)
    # the tolerance was checked on the first (uniform) gas with a margin of 0.7; the clump is
    # less favourable, so allow the full tolerance
    assert rel_rms(kept_p3m, ewald) < 1e-3


def test_direct_matches_numpy_after_compiling():
    positions, side = hard_sphere_gas(NUMBER, seed=5)
    charges = np.random.default_rng(0).uniform(0.5, 1.5, NUMBER)
    d = positions[:, None] - positions[None]
    d -= side * np.round(d / side)
    for _ in range(2):
        assert rel_rms(forces.direct(positions, charges, STRENGTH, box=side, periodic=True),
                       numpy_forces(positions, charges, STRENGTH, d)) < 1e-12
