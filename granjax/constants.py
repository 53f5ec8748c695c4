"""Physical constants and method limits that scene validation needs without importing JAX."""

GRAVITATIONAL_CONSTANT = 6.67e-11  # G [m^3 kg^-1 s^-2] as the thesis uses it

# the smallest relative RMS force error P3M can promise: below it the error table of
# granjax.forces.p3m has no (a, kappa) pair that meets the tolerance
P3M_REACHABLE_TOLERANCE = 1e-4
# the floating-point precisions the long-range methods evaluate in (direct, HLC, P3M)
PRECISIONS = ("float64", "float32")


def strength_from_thesis(c):
    """k = -c G (thesis ch. 4: c = c_b > 0 repulsive, c = c_e < 0 attractive)."""
    return -c * GRAVITATIONAL_CONSTANT
