"""Observables of a particle state (jit-able) and of recorded time series (numpy).

Thesis sec 4.1: the granular temperature is the velocity variance per degree of freedom with
the mean flow removed, mass weighted (eq 4.2); it reduces to eq 4.3 when the mean flow is zero.
"""

import jax
import jax.numpy as jnp
import numpy as np


def kinetic_energy(velocity, mass):
    """Total kinetic energy sum_i m_i v_i^2 / 2 [J]; velocity [N, 3] m/s, mass [N] kg."""
    return 0.5 * jnp.sum(mass[:, None] * velocity**2)


def momentum(velocity, mass):
    """Total momentum sum_i m_i v_i, shape [3] in [kg m/s]."""
    return jnp.sum(mass[:, None] * velocity, axis=0)


def granular_temperature(velocity, mass):
    """Granular temperature T_g [m^2/s^2] of eq 4.2 (f = 3 degrees of freedom).

    ``T_g = (1/(3 <m>)) sum_i (m_i/N) |v_i - u|^2`` with the mass-weighted mean flow ``u``;
    ``<m> T_g`` is the thermal energy per degree of freedom [J].
    """
    n = velocity.shape[0]
    mean_mass = jnp.mean(mass)
    flow = momentum(velocity, mass) / jnp.sum(mass)
    return jnp.sum(mass[:, None] * (velocity - flow) ** 2) / (3.0 * n * mean_mass)


def collision_frequency(time, collisions, number):
    """Collision frequency per particle f = (2/N) dC/dt (eq 4.13) from cumulative counts.

    Args:
      time: [T] record times [s]; collisions: [..., T] cumulative onsets C(t); number: N.
    Returns:
      (midpoint times [T-1], f [..., T-1] in 1/s), finite differences between records.
    """
    time = np.asarray(time, float)
    collisions = np.asarray(collisions, float)
    dt = np.diff(time)
    return 0.5 * (time[1:] + time[:-1]), 2.0 / number * np.diff(collisions, axis=-1) / dt


def dissipation_rate(time, kinetic_energy):
    """Dissipation rate I = dE_kin/dt [W] (eq 4.16) by finite differences between records.

    Returns (midpoint times [T-1], I [..., T-1]); I < 0 while the gas cools. Noise grows as the
    record interval shrinks, so choose records a few collision times apart.
    """
    time = np.asarray(time, float)
    energy = np.asarray(kinetic_energy, float)
    return 0.5 * (time[1:] + time[:-1]), np.diff(energy, axis=-1) / np.diff(time)


def haff_comparison(scene, records, windows=8):
    """A cooling run beside Haff's law and the Enskog frequency, ensemble averaged (thesis ch. 4).

    Haff's law is the solution of the energy balance eq 4.16 / A.26,
    ``E(t) = E(0) / (1 + (1 - r^2) f0_E(0) t / 6)^2`` (eq 4.14 prints 1/2 for the 1/6; that form
    is returned too, as ``thesis_printed_ratio``). The collision frequency is measured over
    ``windows`` equal stretches of the run (eq 4.13; each holds ~1/windows of all collisions, so
    its Poisson error is sqrt(windows / C_total)) against eq 4.12 at the stretch's mean
    sqrt(T_g); ``collision_ratio`` compares the total count with (N/2) int f_E dt.

    Returns a dict of arrays: time [s], collision_times f0_E(0) t, energy_ratio and haff_ratio
    E/E(0), thesis_printed_ratio, window_time [s], frequency and enskog [1/s] per window,
    dissipation and dissipation_theory [W] (eqs 4.16, 4.18), window_temperature [m^2/s^2], f0 [1/s],
    collision_ratio and collisions_total (over all members).
    """
    from granjax import theory

    p = scene.particles
    n, nu = scene.number_density, scene.volume_fraction
    t = records.time
    energy = records.mean("kinetic_energy")
    temperature = records.mean("temperature")
    collisions = records.mean("collisions")
    f0 = float(theory.enskog_frequency(n, p.radius, temperature[0], nu))
    r = scene.contact.restitution
    idx = np.linspace(0, len(t) - 1, windows + 1).round().astype(int)
    window_time, frequency = collision_frequency(t[idx], collisions[idx], p.number)
    root = np.sqrt(temperature)
    mean_root = np.array([root[a:b + 1].mean() for a, b in zip(idx[:-1], idx[1:])])
    predicted = 0.5 * p.number * np.trapezoid(np.asarray(theory.enskog_frequency(n, p.radius, temperature, nu)), t)
    _, dissipation = dissipation_rate(t[idx], energy[idx])
    middle = 0.5 * (temperature[idx][1:] + temperature[idx][:-1])
    return {
        "time": t, "collision_times": f0 * t, "energy_ratio": energy / energy[0],
        "haff_ratio": np.asarray(theory.haff_energy(t, energy[0], f0, r)) / energy[0],
        "thesis_printed_ratio": 1.0 / (1.0 + 0.5 * f0 * (1.0 - r**2) * t) ** 2,
        "window_time": window_time, "frequency": frequency,
        "enskog": np.asarray(theory.enskog_frequency(n, p.radius, mean_root**2, nu)),
        "dissipation": dissipation,
        "dissipation_theory": -0.5 * p.number * np.asarray(theory.enskog_frequency(n, p.radius, middle, nu))
        * (1.0 - r**2) * p.mass * middle,
        "window_temperature": middle, "f0": f0, "collision_ratio": collisions[-1] / predicted,
        "collisions_total": collisions[-1] * records["collisions"].shape[0],
    }


def pair_distribution(positions, box, edges, *, block=256):
    """Radial pair distribution g(r) of periodic configurations (minimum image, eq 4.11).

    Args:
      positions: [..., N, 3] in a periodic box (leading axes are snapshots/members, averaged).
      box: scalar or [3] box edges [m]; edges: [B+1] bin edges [m], at most half the shortest edge.
      block: rows of the distance matrix formed at a time (memory ~ block * N).
    Returns:
      (bin centres [B], g [B]): pair counts over the ideal-gas count N(N-1)/2 * shell / V.
    """
    positions = jnp.asarray(positions, dtype=float)
    configurations = positions.reshape((-1,) + positions.shape[-2:])
    number = configurations.shape[1]
    box = jnp.broadcast_to(jnp.asarray(box, dtype=float), (3,))
    edges = jnp.asarray(edges, dtype=float)
    rows = -(-number // block) * block
    index = jnp.arange(rows)

    def counts(configuration):
        padded = jnp.concatenate([configuration, jnp.zeros((rows - number, 3))])

        def row_block(start):
            i = jax.lax.dynamic_slice(index, (start,), (block,))
            d = jax.lax.dynamic_slice(padded, (start, 0), (block, 3))[:, None, :] - configuration[None]
            d = d - box * jnp.round(d / box)
            r = jnp.sqrt(jnp.sum(d**2, axis=-1))
            keep = (i[:, None] < jnp.arange(number)[None]) & (i[:, None] < number)  # each pair once
            return jnp.histogram(jnp.where(keep, r, -1.0), bins=edges)[0]

        return jnp.sum(jax.lax.map(row_block, jnp.arange(0, rows, block)), axis=0)

    total = jnp.sum(jax.lax.map(counts, configurations), axis=0)
    shells = 4.0 / 3.0 * jnp.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    ideal = configurations.shape[0] * 0.5 * number * (number - 1) * shells / jnp.prod(box)
    return 0.5 * (edges[1:] + edges[:-1]), total / ideal


def contact_value(positions, box, radius, *, bin_width=0.05, fit_range=(1.0, 1.4)):
    """g(2a) of equal spheres by linear extrapolation of g(r) to contact (thesis appendix C).

    g(r) is histogrammed in bins of ``bin_width`` x 2a from r/2a = ``fit_range[0]``, fitted with
    a straight line over ``fit_range`` (where it is steepest, Fig C.1) and evaluated at the
    range's start (r = 2a by default). Pairs closer than 2a are left out: in a soft-sphere gas they
    are pairs caught mid-collision, which a hard-sphere gas does not have. Appendix C suggests adding
    them to the first bin; with overlaps of a few per cent of a radius that overestimates g(2a) at
    nu = 0.076 by ~12 % (measured, tests/test_pair_distribution.py), while leaving them out
    reproduces eq 4.8. An independent estimate is the collision rate route of eq 4.23,
    ``g0(2a) * f_E/f0_E`` (:func:`granjax.studies.sweep.collision_ratio`).

    Args:
      positions: [N, 3] or [..., N, 3] periodic configurations (a stack is pooled).
      box: box edge(s) [m]; radius: a [m].
    Returns:
      the estimate of g(2a) (a jax scalar).
    """
    diameter = 2.0 * radius
    low, high = fit_range
    bins = int(round((high - low) / bin_width))
    edges = diameter * (low + bin_width * jnp.arange(bins + 1))
    centres, g = pair_distribution(positions, box, edges)
    slope, intercept = jnp.polyfit(centres / diameter, g, 1)
    return slope * low + intercept


def smooth_contact_value(positions, box, radius, *, width=0.1):
    """A differentiable stand-in for g(2a): g(r) averaged over the contact shell with a smooth bump.

    The kernel ``K(r) = exp(-1/(1 - u^2))``, ``u = (r - 2a(1 + width))/(2a width)``, lives on
    2a < r < 2a(1 + 2 width) and vanishes smoothly at both ends, so the estimate is infinitely
    differentiable in the positions (pairs entering contact or overlapping do not make it jump)
    and jax.grad passes through it and a simulation (``d g/d k``, tests/test_gradients.py). It
    estimates the kernel-weighted mean of g over the shell, i.e. g a little beyond contact:
    below g(2a) of :func:`contact_value` where g falls with r.

    Args:
      positions: [N, 3] periodic configuration; box: edge(s) [m]; radius: a [m]; width: shell
        half-width in diameters.
    """
    positions = jnp.asarray(positions, dtype=float)
    number = positions.shape[0]
    box = jnp.broadcast_to(jnp.asarray(box, dtype=float), (3,))
    diameter = 2.0 * radius
    centre, half = diameter * (1.0 + width), diameter * width

    def bump(r):
        u = (r - centre) / half
        inside = jnp.abs(u) < 1.0
        return jnp.where(inside, jnp.exp(-1.0 / (1.0 - jnp.where(inside, u, 0.0) ** 2)), 0.0)

    i, j = jnp.triu_indices(number, k=1)
    d = positions[i] - positions[j]
    d = d - box * jnp.round(d / box)
    r = jnp.sqrt(jnp.sum(d**2, axis=-1))
    shell = jnp.linspace(centre - half, centre + half, 2001)
    weight = jnp.trapezoid(bump(shell) * 4.0 * jnp.pi * shell**2, shell)
    ideal = 0.5 * number * (number - 1) * weight / jnp.prod(box)
    return jnp.sum(bump(r)) / ideal
