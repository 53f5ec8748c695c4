"""The Ornstein-Zernike solver (granjax.theory.liquid) against published numbers and exact relations.

Tolerances: the grid's own error (second order in the spacing, measured below by halving it),
the quoted accuracy of the closures in the literature, and finite differences for gradients.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from granjax.theory import liquid

FINE = liquid.RadialGrid(points=128, diameters=32)


def _contact(eta, closure, grid=liquid.RadialGrid()):
    return float(liquid.pair_correlation(eta, 0.0, closure=closure, grid=grid, ramp=1).contact)


@pytest.mark.parametrize("eta", [0.1, 0.2, 0.3, 0.4])
def test_percus_yevick_contact_value_is_the_analytic_one(eta):
    """Hard spheres, PY: g(2a+) = (1 + eta/2)/(1 - eta)^2 (Wertheim, Thiele 1963). The grid error
    falls as dr^2 (x4 a halving, 64 -> 128 points a diameter), so the Richardson value
    (4 g_128 - g_64)/3 must meet the analytic one far closer than either."""
    exact = (1 + eta / 2) / (1 - eta) ** 2
    coarse, fine = _contact(eta, "py"), _contact(eta, "py", FINE)
    assert abs(coarse / exact - 1) < 1.2e-3
    assert 3.5 < (coarse - exact) / (fine - exact) < 4.5
    assert abs((4 * fine - coarse) / 3 / exact - 1) < 2e-5


@pytest.mark.parametrize("eta", [0.1, 0.2, 0.3, 0.4])
def test_reference_hnc_hard_spheres_sit_near_carnahan_starling(eta):
    """RHNC with the Malijevsky-Labik bridge reproduces simulated hard-sphere contact values to
    about 1 %, where HNC overshoots (at eta = 0.4 by 24 %) and PY undershoots (10 %):
    Carnahan-Starling (1 - eta/2)/(1 - eta)^3, itself within ~1 % of simulation here."""
    cs = (1 - eta / 2) / (1 - eta) ** 3
    assert abs(_contact(eta, "rhnc") / cs - 1) < 0.01
    assert _contact(eta, "hnc") > _contact(eta, "rhnc") > _contact(eta, "py")


@pytest.mark.parametrize("eta", [0.1, 0.2, 0.3, 0.4])
def test_the_coulomb_bridge_is_its_published_hard_sphere_closure_at_zero_coupling(eta):
    """At x = 0 the BPGG closure is the hard-sphere closure Ballone et al. built it as: at their
    s = 15/8 contact values within ~0.5 % of Carnahan-Starling (itself within ~1 % of simulation
    here), where Martynov-Sarkisov (s = 2) falls a few % below it at eta = 0.4 and HNC (s = 1)
    overshoots by 24 %; s = 1 is HNC exactly."""
    cs = (1 - eta / 2) / (1 - eta) ** 3
    contact = {s: float(liquid.pair_correlation(eta, 0.0, closure="bpgg", bridge_strength=s, ramp=1).contact)
               for s in (1.0, 15 / 8, 2.0)}
    assert abs(contact[15 / 8] / cs - 1) < 0.005
    assert contact[1.0] > contact[15 / 8] > contact[2.0]
    assert contact[1.0] == pytest.approx(_contact(eta, "hnc"), rel=1e-12)


def test_the_coulomb_bridge_holds_over_the_sweeps_states():
    """With gamma* renormalised at the Wigner-Seitz radius the closure stays defined (1 + s gamma* > 0)
    from the dilute gas to nu = 0.23 and x = 25: every state of the sweeps has a solution, and
    its barrier lies within 5 % of HNC's (the bridge is a correction to HNC, of order gamma*^2)."""
    volume_fractions = jnp.array([0.01, 0.076, 0.23])
    for x in (9.0, 25.0):
        bpgg = jax.vmap(lambda nu: liquid.barrier_ratio(nu, x, closure="bpgg"))(volume_fractions)
        hnc = jax.vmap(lambda nu: liquid.barrier_ratio(nu, x))(volume_fractions)
        np.testing.assert_allclose(np.asarray(bpgg), np.asarray(hnc), rtol=0.05)


def _ocp_energy_mc(gamma):
    """The one-component plasma's excess energy per particle, beta U/N, from the Monte Carlo fit of
    Slattery, Doolen and DeWitt (Phys. Rev. A 26, 2255, 1982), valid for 1 <= Gamma <= 160."""
    return -0.89752 * gamma + 0.94544 * gamma**0.25 + 0.17954 * gamma**-0.25 - 0.80049


@pytest.mark.parametrize("gamma", [1.0, 10.0, 100.0])
def test_hnc_one_component_plasma_energy_within_one_percent_of_monte_carlo(gamma):
    """Point charges in a neutralising background, lengths in Wigner-Seitz radii (rho = 3/(4 pi):
    volume_fraction 1/8), beta u = Gamma/r. HNC is known to lie within ~1 % of the simulated
    energies over Gamma = 1-100 (e.g. Ng, J. Chem. Phys. 61, 2680, 1974)."""
    result = liquid.pair_correlation(0.125, gamma, hard_core=False, ramp=12)
    energy = float(liquid.excess_energy(result, 0.125, gamma))
    assert abs(energy / _ocp_energy_mc(gamma) - 1) < 0.01


@pytest.mark.parametrize("gamma", [1.0, 10.0, 100.0])
def test_the_coulomb_bridge_brings_the_plasma_energy_closer_to_monte_carlo(gamma):
    """The point plasma again: the BPGG bridge (s = 15/8 on Ng's renormalised gamma*) is a
    correction to HNC that must not make the energy worse, and it stays within the same 1 %."""
    energies = {c: float(liquid.excess_energy(liquid.pair_correlation(0.125, gamma, closure=c, hard_core=False,
                                                                      ramp=12), 0.125, gamma)) for c in ("hnc", "bpgg")}
    errors = {c: abs(e / _ocp_energy_mc(gamma) - 1) for c, e in energies.items()}
    assert errors["bpgg"] < min(errors["hnc"], 0.01)


@pytest.mark.parametrize("volume_fraction, coupling", [(0.076, 4.0), (0.152, 20.0)])
def test_perfect_screening_and_the_stillinger_lovett_rule(volume_fraction, coupling):
    """A neutralising background screens every charge perfectly, S(0) = 0, and the second moment
    obeys Stillinger-Lovett, S(k) = k^2/kappa^2 + O(k^4) with kappa^2 = 4 pi rho x (x in units
    of the diameter): at the grid's first k (k/kappa ~ 0.01-0.04) the O(k^4) term is < 0.2 %."""
    result = liquid.pair_correlation(volume_fraction, coupling)
    kappa2 = 4 * math.pi * (6 * volume_fraction / math.pi) * coupling
    k, s = float(result.k[0]), float(result.structure_factor[0])
    assert abs(s * kappa2 / k**2 - 1) < 2e-3


def test_the_contact_value_converges_with_the_grid_and_the_box():
    """At nu = 0.076, x = 8 the contact value moves by < 1e-3 when the spacing halves or the box
    doubles: the default grid's error is below the sweeps' statistical errors (~1-3 %)."""
    base = float(liquid.pair_correlation(0.076, 8.0).contact)
    finer = float(liquid.pair_correlation(0.076, 8.0, grid=FINE).contact)
    wider = float(liquid.pair_correlation(0.076, 8.0, grid=liquid.RadialGrid(64, 64)).contact)
    assert abs(finer / base - 1) < 1e-3
    assert abs(wider / base - 1) < 1e-6


@pytest.mark.parametrize("closure, bridge, value", [("rhnc", "bridge_packing", 0.076),
                                                    ("bpgg", "bridge_strength", 15 / 8)])
def test_gradients_by_implicit_differentiation_match_finite_differences(closure, bridge, value):
    def contact(nu, x, parameter):
        return liquid.pair_correlation(nu, x, closure=closure, **{bridge: parameter}).contact

    point = (0.076, 4.0, value)
    gradient = jax.grad(contact, argnums=(0, 1, 2))(*point)
    for k, analytic in enumerate(gradient):
        step = 1e-5 * point[k]
        up, down = list(point), list(point)
        up[k] += step
        down[k] -= step
        numeric = (float(contact(*up)) - float(contact(*down))) / (2 * step)
        # central differences: truncation ~ step^2 g''' and round-off ~ 1e-12 / step
        assert abs(float(analytic) / numeric - 1) < 1e-6, (k, float(analytic), numeric)


def test_barrier_ratio_limits_and_a_vmapped_table():
    """g(2a)/g0(2a) is 1 at x = 0; in the dilute limit it tends to the Debye-Hueckel barrier
    exp(-x/(1 + kappa 2a)) (the limiting law; screening still lowers the barrier by 7 % at
    nu = 1e-4, kappa 2a = 0.07, so the two-particle exp(-x) of eq 4.17 is reached only as
    kappa -> 0); a vmapped table equals the point-by-point values."""
    from granjax import theory

    assert float(liquid.barrier_ratio(0.076, 0.0)) == pytest.approx(1.0, abs=1e-12)
    dilute = float(liquid.barrier_ratio(1e-4, 2.0))
    # the effective barrier -ln(ratio) against DH's x/(1 + kappa 2a): first order in kappa 2a,
    # so within a few (kappa 2a)^2 x ~ 1 %
    assert math.log(dilute) / math.log(float(theory.screened_correction(2.0, 1e-4))) == pytest.approx(1.0, abs=0.01)
    assert dilute > math.exp(-2.0)
    table = jax.vmap(lambda x: liquid.barrier_ratio(0.076, x))(jnp.array([1.0, 4.0, 9.0]))
    single = [float(liquid.barrier_ratio(0.076, x)) for x in (1.0, 4.0, 9.0)]
    np.testing.assert_allclose(np.asarray(table), single, rtol=1e-10)


def test_barrier_correction_interpolates_the_solver_and_drives_the_cooling_ode():
    """The tabulated correction equals the solver on its nodes and within 5e-3 between them
    (linear in ln g(2a) on square-spaced nodes; measured 1.1e-3 at x = 0.5 with 26 nodes to 25,
    2.5e-3 at x = 1.25 with the 11 nodes to 10 here). In eq 4.18 it lies between the two bounds the physics sets: screening
    lowers the barrier (g(2a)/g0(2a) > exp(-x), less energy left than the two-particle theory
    predicts) but never removes it (< 1, more energy left than Haff's law)."""
    from granjax import theory

    factor = liquid.barrier_correction(0.076, max_coupling=10.0, points=11)
    nodes = 10.0 * np.linspace(0.0, 1.0, 11) ** 2
    np.testing.assert_allclose(np.asarray(factor(nodes[[3, 7, 10]])),
                               [float(liquid.barrier_ratio(0.076, x)) for x in nodes[[3, 7, 10]]], rtol=1e-10)
    between = 0.5 * (nodes[3] + nodes[4])
    assert float(factor(between)) == pytest.approx(float(liquid.barrier_ratio(0.076, between)), rel=5e-3)
    assert float(factor(12.0)) < float(factor(10.0))  # continued past the table, still falling
    kw = dict(mass=5.2e-7, radius=5e-4, volume_fraction=0.076, contact_energy=1.46e-10, number=1000)
    times = np.linspace(0.0, 50.0, 6)
    energy = {name: float(theory.cooling_curve(times, 1e-4, 0.85, correction=c, **kw).kinetic_energy[-1])
              for name, c in (("haff", None), ("two-particle", theory.repulsive_correction), ("hnc", factor))}
    assert energy["haff"] < energy["hnc"] < energy["two-particle"]


def test_clustering_threshold_is_jeans_over_the_hard_sphere_compressibility():
    """In a box of 60 diameters the longest wave (k_L = 0.105 per diameter) sees the fluid's
    k -> 0 stiffness: with Percus-Yevick the threshold is -1/x_J times S(0) = (1 - eta)^4/
    (1 + 2 eta)^2, the PY compressibility (analytic), up to the O(k_L^2) rise of S(k), < 2 %
    here; a dilute gas has S -> 1 and the bare Jeans threshold."""
    for eta, tolerance in ((0.076, 0.02), (0.001, 0.005)):
        box = 60.0
        jeans = (2.0 * math.pi / box) ** 2 / (4.0 * math.pi * 6.0 * eta / math.pi)  # -x_J
        compressibility = (1.0 - eta) ** 4 / (1.0 + 2.0 * eta) ** 2
        threshold = liquid.clustering_threshold(eta, box, closure="py")
        assert threshold == pytest.approx(compressibility / jeans, rel=tolerance)
    with pytest.raises(ValueError, match="box"):
        liquid.clustering_threshold(0.076, 100.0)


def test_bad_inputs_are_refused_with_the_parameter_named():
    with pytest.raises(ValueError, match="coupling = -1: attraction"):
        liquid.pair_correlation(0.076, -1.0)
    with pytest.raises(ValueError, match="volume_fraction"):
        liquid.pair_correlation(0.6, 1.0)
    with pytest.raises(ValueError, match="closure"):
        liquid.pair_correlation(0.076, 1.0, closure="msa")
    with pytest.raises(ValueError, match="bridge_strength"):
        liquid.pair_correlation(0.076, 1.0, closure="bpgg", bridge_strength=0.5)
    with pytest.raises(ValueError, match="max_coupling"):
        liquid.barrier_correction(0.076, max_coupling=0.0)
