"""The energy balance of a homogeneous cooling gas with a corrected collision frequency (eqs 4.18, 4.28).

``dE_kin/dt = -f_E(T_g) N/2 (1 - r^2) m T_g`` with ``E_kin = (3/2) N m T_g`` and
``f_E = f0_E(T_g) * correction(E/(m T_g))``. It is integrated with diffrax in ``log T_g`` (the
temperature falls by orders of magnitude; its logarithm changes smoothly), so that the solution is
differentiable with respect to every parameter by ``jax.grad``. With no correction it is Haff's law
(eq 4.14), which the tests use to check the solver.
"""

from typing import Callable, NamedTuple

import diffrax
import jax.numpy as jnp

from granjax.theory.kinetic import dissipation_rate, enskog_frequency, number_density


class CoolingCurve(NamedTuple):
    """The predicted history at the requested times (arrays of the times' shape)."""

    time: jnp.ndarray  #: [s]
    temperature: jnp.ndarray  #: T_g [m^2/s^2]
    kinetic_energy: jnp.ndarray  #: E_kin = (3/2) N m T_g [J]
    frequency: jnp.ndarray  #: f_E per particle [1/s]
    dissipation_rate: jnp.ndarray  #: I = dE_kin/dt [W]


def cooling_curve(
    times,
    initial_temperature,
    restitution,
    *,
    mass,
    radius,
    volume_fraction,
    number=1,
    contact_energy=0.0,
    correction: Callable | None = None,
    rtol=1e-10,
    max_steps=65536,
) -> CoolingCurve:
    """Solve eq 4.18 (repulsion) or eq 4.28 (attraction) from t = 0 to the given times.

    Args:
      times: [T] non-decreasing output times >= 0 [s].
      initial_temperature: T_g(0) [m^2/s^2]; restitution: r; mass m [kg]; radius a [m];
        volume_fraction nu; number N (only scales E_kin and I).
      contact_energy: E_b or E_e [J] entering the order parameter x = E/(m T_g).
      correction: ``factor(x)`` multiplying the Enskog frequency, e.g.
        :func:`granjax.theory.repulsive_correction` or
        ``lambda x: quadratic_barrier_correction(x, *barrier_fit_parameters(nu))``; None is Haff.
      rtol: relative tolerance of the adaptive Dormand-Prince 8(7) solver.
    """
    times = jnp.asarray(times, dtype=float)
    density = number_density(volume_fraction, radius)
    factor = (lambda x: 1.0) if correction is None else correction

    def frequency(temperature):
        return enskog_frequency(density, radius, temperature, volume_fraction) * factor(
            contact_energy / (mass * temperature))

    def log_temperature_rate(t, log_temperature, args):
        return -frequency(jnp.exp(log_temperature)) * (1.0 - restitution**2) / 3.0

    solution = diffrax.diffeqsolve(
        diffrax.ODETerm(log_temperature_rate), diffrax.Dopri8(), t0=0.0, t1=times[-1], dt0=None,
        y0=jnp.log(jnp.asarray(initial_temperature, dtype=float)), saveat=diffrax.SaveAt(ts=times),
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol * 1e-2), max_steps=max_steps)
    temperature = jnp.exp(solution.ys)
    rate = frequency(temperature)
    return CoolingCurve(times, temperature, 1.5 * number * mass * temperature, rate,
                        dissipation_rate(rate, number, restitution, mass, temperature))
