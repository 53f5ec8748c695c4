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
