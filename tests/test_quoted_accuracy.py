"""The accuracy figures docs/methods/long_range.md quotes, each held at the quoted value.

The configurations are the page's (and benchmarks/longrange.py's): non-overlapping spheres of
a = 0.5 mm at nu = 0.076, N = 1000, like charges. The references are independent of the code
under test: a numpy Ewald sum for the periodic sum, numpy pair sums for the direct and the
covered images. The errors are deterministic (fixed configurations), so each quoted figure is
held within a stated band around it: a change of method that moves a figure out of its band
must change the page too.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from granjax.boundary import Boundary
from granjax.forces.hlc import hlc
from granjax.initial import box_side, random_gas
from tests.reference import hard_sphere_gas, numpy_ewald, numpy_forces, rel_rms

NUMBER = 1000
# the page's figures (relative RMS force errors): the minimum image held to +-0.01, each HLC
# figure (periodic against its exact cover and against the periodic sum, open against the
# direct sum; near field "cells") to 10 % of itself
MINIMUM_IMAGE = 0.116
HLC_PERIODIC_COVER = {"m": 0.20, "m+q": 0.145}
HLC_PERIODIC_SUM = {"m": 0.23, "m+q": 0.185}
HLC_OPEN = {"m": 0.10, "m+q": 0.039}


@pytest.fixture(scope="module")
def periodic_gas():
    positions, side = hard_sphere_gas(NUMBER)
    charges = np.ones(NUMBER)
    ewald, _ = numpy_ewald(positions, charges, -1.0, side, alpha=7.0 / side)
    return positions, charges, side, ewald


def test_the_minimum_image_is_off_the_periodic_sum_as_quoted(periodic_gas):
    positions, charges, side, ewald = periodic_gas
    d = positions[:, None] - positions[None]
    d -= side * np.round(d / side)
    assert rel_rms(numpy_forces(positions, charges, -1.0, d), ewald) == pytest.approx(MINIMUM_IMAGE, abs=0.01)


@pytest.mark.parametrize("order", ["m", "m+q"])
def test_hlc_periodic_errors_as_quoted(periodic_gas, order):
    positions, charges, side, ewald = periodic_gas
    common = dict(box=side, periodic=True, levels=2, near_field="cells", background=True)
    cover = np.asarray(hlc(positions, charges, -1.0, order="exact", **common))
    force = np.asarray(hlc(positions, charges, -1.0, order=order, **common))
    assert rel_rms(force, cover) == pytest.approx(HLC_PERIODIC_COVER[order], rel=0.1)
    assert rel_rms(force, ewald) == pytest.approx(HLC_PERIODIC_SUM[order], rel=0.1)


@pytest.mark.parametrize("order", ["m", "m+q"])
def test_hlc_open_cube_errors_as_quoted(order):
    side = box_side(NUMBER, 5e-4, 0.076)
    positions = np.asarray(random_gas(jax.random.PRNGKey(0), jnp.full(NUMBER, 5e-4), Boundary("walls", (side,) * 3)))
    charges = np.ones(NUMBER)
    exact = numpy_forces(positions, charges, -1.0, positions[:, None] - positions[None])
    force = hlc(positions, charges, -1.0, box=side, periodic=False, levels=2, order=order, near_field="cells")
    assert rel_rms(force, exact) == pytest.approx(HLC_OPEN[order], rel=0.1)
