"""Kinetic theory against the thesis's tables and its own limits."""

import jax
import numpy as np

from granjax import theory


def test_g0_contact_value_at_the_thesis_density():
    assert abs(float(theory.g0_contact(0.076)) - 1.219) < 5e-4  # the 1.219 quoted in secs 4.1.3, 4.3.1


def test_table_4_4_instability_thresholds_to_two_digits():
    # Table 4.4: N = 1000, a = 5e-4; columns nu, L, l_opt, r_cl, r_sh ("-": no threshold)
    rows = [(0.010, 0.037, 0.374, None, None), (0.038, 0.024, 0.912, None, None), (0.076, 0.019, 1.446, None, 0.70),
            (0.152, 0.015, 2.296, 0.48, 0.89), (0.300, 0.012, 3.612, 0.83, 0.95)]
    for nu, side, length, r_cl, r_sh in rows:
        # l_opt from nu and L agrees with the table within the rounding of L to 3 digits
        assert abs(theory.optical_length(nu, side, 5e-4) / length - 1) < 0.03
        got_cl, got_sh = map(float, theory.instability_restitution(length))
        for got, want in ((got_cl, r_cl), (got_sh, r_sh)):
            if want is None:
                assert np.isnan(got)
            else:
                # two digits, i.e. within one unit of the last printed digit: the table rounds some
                # values (0.6965 -> 0.70) and truncates others (0.9578 -> 0.95)
                assert abs(got - want) < 0.01, (nu, got, want)


def test_eq_4_26_reproduces_table_4_2_to_two_digits():
    table = {0.152: (0.187, 0.0085), 0.076: (0.336, 0.0201), 0.038: (0.500, 0.0331), 0.010: (0.736, 0.0514)}
    for nu, (delta, epsilon) in table.items():
        got_delta, got_epsilon = map(float, theory.barrier_fit_parameters(nu))
        assert abs(got_delta - delta) < 0.005 + 0.01 * delta, (nu, got_delta)
        assert abs(got_epsilon - epsilon) < 0.0005 + 0.05 * epsilon, (nu, got_epsilon)


def test_two_particle_corrections_limits():
    x = np.array([0.0, 1e-3, 50.0])
    np.testing.assert_allclose(theory.repulsive_correction(x), [1.0, np.exp(-1e-3), np.exp(-50.0)], rtol=1e-15)
    np.testing.assert_allclose(theory.attractive_correction(x), [1.0, 2 - np.exp(-1e-3), 2.0], rtol=1e-15)
    # Haff limit: no long-range force (x = 0) leaves the Enskog frequency unchanged
    assert float(theory.repulsive_correction(0.0)) == float(theory.attractive_correction(0.0)) == 1.0


def test_haff_energy_solves_the_energy_balance():
    """E(t) of eq 4.14 (with 1/6) satisfies dE/dt = -f_E N/2 (1-r^2) m T_g with f_E ~ T_g^(1/2)."""
    e0, f0, r, n, m = 1.5e-7, 12.0, 0.9, 1000, 1.0472e-6
    t = 0.7
    energy = lambda s: theory.haff_energy(s, e0, f0, r)
    temperature = energy(t) / (1.5 * n * m)
    frequency = f0 * np.sqrt(energy(t) / e0)
    rate = -frequency * n / 2 * (1 - r**2) * m * temperature
    np.testing.assert_allclose(jax.grad(energy)(t), rate, rtol=1e-12)
    np.testing.assert_allclose(theory.haff_frequency(t, f0, r), frequency, rtol=1e-12)


def test_taylor_forms_agree_with_exact_factors_to_third_order():
    """A.19/A.21 truncate exp(-x) after x^2: the remainder is x^3/6 to leading order."""
    x = np.geomspace(1e-3, 1e-1, 9)
    for exact, taylor in ((theory.repulsive_correction, theory.repulsive_correction_taylor),
                          (theory.attractive_correction, theory.attractive_correction_taylor)):
        remainder = np.abs(np.asarray(taylor(x)) - np.asarray(exact(x)))
        slope = np.polyfit(np.log(x), np.log(remainder), 1)[0]
        assert abs(slope - 3.0) < 0.02, slope
        np.testing.assert_allclose(remainder / x**3, 1 / 6, rtol=0.03)


def test_erf_forms_equal_the_velocity_integrals_of_appendix_a():
    """A.29 and A.30 against quadrature of the integrals as the thesis writes them, at two T_g."""
    from scipy.integrate import quad

    for temperature in (1.0, 3.7):
        for x in (0.0, 0.05, 0.7, 2.0, 9.0):
            critical = np.sqrt(2.0 * temperature * x)  # v_n,cr^2 / (2 T_g) = x
            weight = lambda v: np.exp(-v**2 / (2.0 * temperature))
            repulsive = -quad(lambda v: (v + critical) * weight(v), -np.inf, -critical)[0] / temperature
            attractive = (quad(lambda v: (v - critical) * weight(v), 0.0, critical)[0]
                          - quad(lambda v: (v - critical) * weight(v), -np.inf, 0.0)[0]) / temperature
            np.testing.assert_allclose(theory.repulsive_correction_erf(x), repulsive, rtol=1e-9, atol=1e-14)
            np.testing.assert_allclose(theory.attractive_correction_erf(x), attractive, rtol=1e-9)
    # without the speed modification the same integrals are A.18 and A.20
    x, temperature = 1.3, 2.0
    critical = np.sqrt(2.0 * temperature * x)
    plain = -quad(lambda v: v * np.exp(-v**2 / (2 * temperature)), -np.inf, -critical)[0] / temperature
    np.testing.assert_allclose(theory.repulsive_correction(x), plain, rtol=1e-10)


def test_correction_limits():
    for factor in (theory.repulsive_correction, theory.repulsive_correction_erf, theory.attractive_correction,
                   theory.attractive_correction_erf, theory.repulsive_correction_taylor,
                   theory.attractive_correction_taylor):
        assert float(factor(0.0)) == 1.0  # x -> 0: Haff
    for factor, limit in ((theory.repulsive_correction, 0.0), (theory.repulsive_correction_erf, 0.0),
                          (theory.attractive_correction, 2.0), (theory.attractive_correction_erf, 2.0)):
        assert abs(float(factor(400.0)) - limit) < 1e-6, factor
    # the erf modification strengthens both: fewer repulsive, more attractive collisions (Fig A.2)
    x = np.linspace(0.1, 5, 20)
    assert np.all(theory.repulsive_correction_erf(x) < theory.repulsive_correction(x))
    assert np.all(theory.attractive_correction_erf(x) > theory.attractive_correction(x))


def test_effective_barrier_models():
    x = np.linspace(0.0, 20.0, 41)
    # each model reduces to the two-particle factor when its many-body parameters vanish
    np.testing.assert_allclose(theory.linear_barrier_correction(x, 1.0), np.exp(-x), rtol=1e-15)
    np.testing.assert_allclose(theory.power_barrier_correction(x, 1.0, 0.0, 1.0), np.exp(-x), rtol=1e-15)
    np.testing.assert_allclose(theory.quadratic_barrier_correction(x, 1.0, 0.0), np.exp(-x), rtol=1e-15)
    # footnote 9: eq 4.24 with gamma = 1 is eq 4.21 with alpha = 1 - beta
    np.testing.assert_allclose(theory.power_barrier_correction(x, 1.0, 0.3, 1.0), np.exp(-0.7 * x), rtol=1e-12)
    np.testing.assert_allclose(theory.attractive_linear_correction(1e-4, 0.75),
                               2 - np.exp(-0.75e-4), rtol=1e-8)
    # Table 4.1 Fit B is the stretched exponential through the Arrhenius slopes of Table 4.2 (Fit 1);
    # the text quotes alpha ~ 0.3 at nu = 0.076 and ~ 0.7 at nu = 0.010 for both fits
    for nu, row in theory.THESIS_TABLE_4_2.items():
        assert abs(float(theory.arrhenius_alpha(nu, "B")) - row["alpha_1"]) < 0.035, nu
    for fit in ("A", "B"):
        assert abs(float(theory.arrhenius_alpha(0.076, fit)) - 0.3) < 0.03
        assert abs(float(theory.arrhenius_alpha(0.010, fit)) - 0.7) < 0.05
        assert float(theory.arrhenius_alpha(0.0, fit)) == 1.0


def test_contact_energy_and_order_parameter():
    # thesis scene: c_b = 2e7 with c = m: k = -c_b G, E_b = |k| m^2 / (2a)
    from granjax.forces import GRAVITATIONAL_CONSTANT, strength_from_thesis
    mass, radius = 1.0472e-6, 5e-4
    energy = theory.contact_energy(strength_from_thesis(2e7), mass, radius)
    np.testing.assert_allclose(energy, 2e7 * GRAVITATIONAL_CONSTANT * mass**2 / (2 * radius), rtol=1e-15)
    np.testing.assert_allclose(theory.order_parameter(energy, mass, 1e-4), energy / (mass * 1e-4), rtol=1e-15)


GAS = dict(mass=1.0472e-6, radius=5e-4, volume_fraction=0.076, number=1000)


def test_cooling_ode_without_correction_is_haff_to_1e_8():
    t = np.linspace(0.0, 20.0, 41)
    curve = theory.cooling_curve(t, 1e-4, 0.85, **GAS)
    f0 = theory.enskog_frequency(theory.number_density(0.076, 5e-4), 5e-4, 1e-4, 0.076)
    haff = theory.haff_energy(t, 1.5 * 1000 * GAS["mass"] * 1e-4, f0, 0.85)
    np.testing.assert_allclose(curve.kinetic_energy, haff, rtol=1e-8)
    np.testing.assert_allclose(curve.frequency, theory.haff_frequency(t, f0, 0.85), rtol=1e-8)
    # I* of the prediction is the Haff line of Fig 4.9 for any energy scale
    n, e = theory.number_density(0.076, 5e-4), 3e-11
    star = theory.dimensionless_dissipation(curve.dissipation_rate, 1000, n, 5e-4, theory.g0_contact(0.076),
                                            GAS["mass"], e)
    np.testing.assert_allclose(star, theory.haff_dimensionless_dissipation(
        GAS["mass"] * curve.temperature / e, 0.85), rtol=1e-12)


def test_cooling_ode_gradient_matches_finite_difference():
    t = np.linspace(0.0, 5.0, 6)
    energy = lambda r: theory.cooling_curve(t, 1e-4, r, **GAS, contact_energy=5e-11,
                                            correction=theory.repulsive_correction).kinetic_energy[-1]
    gradient = jax.grad(energy)(0.9)
    h = 1e-5
    difference = (energy(0.9 + h) - energy(0.9 - h)) / (2 * h)
    np.testing.assert_allclose(gradient, difference, rtol=1e-6)  # central difference error ~ h^2


def test_cooling_ode_with_a_barrier_against_scipy():
    """Eq 4.18 with exp(-x), solved independently with scipy's LSODA in T_g."""
    from scipy.integrate import solve_ivp

    mass, radius, nu, e_b, r = GAS["mass"], GAS["radius"], 0.076, 2e-10, 0.85
    n = float(theory.number_density(nu, radius))
    f0 = lambda temp: 16 * n * radius**2 * np.sqrt(np.pi) * float(theory.g0_contact(nu)) * np.sqrt(temp)
    rhs = lambda t, temp: -f0(temp[0]) * np.exp(-e_b / (mass * temp[0])) * (1 - r**2) * temp / 3
    t = np.linspace(0.0, 50.0, 11)
    reference = solve_ivp(rhs, (0, 50), [1e-4], t_eval=t, rtol=1e-12, atol=1e-20, method="LSODA").y[0]
    curve = theory.cooling_curve(t, 1e-4, r, mass=mass, radius=radius, volume_fraction=nu,
                                 contact_energy=e_b, correction=theory.repulsive_correction)
    np.testing.assert_allclose(curve.temperature, reference, rtol=1e-7)
    # cooling is slower than Haff once x grows (Fig 4.8)
    haff = theory.cooling_curve(t, 1e-4, r, mass=mass, radius=radius, volume_fraction=nu)
    assert np.all(curve.temperature[1:] > haff.temperature[1:])
