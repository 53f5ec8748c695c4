"""The long-range method and the multiple-time-stepping factor chosen for a scene.

A scene may leave both to granjax: ``long_range.method = "auto"`` (with its ``tolerance``)
and ``long_range.every = 0``. :func:`resolved` turns such a scene into a concrete one on the
run's first positions, and writes what it chose and why into ``long_range.chosen`` (so the run
summary, the H5MD ``/parameters`` and a resumed run all carry it).

* Method. A periodic box gets the P3M at the tolerance: of the periodic methods it is the only
  accurate one that is also fast (the minimum-image direct sum and HLC are not the periodic
  sum; PME costs 2-4x the P3M at 1e-3). Open and wall-bounded boxes get the cheaper, by the
  cost model, of the exact direct sum and the P3M at the tolerance.
* Outer step. Impulse multiple time stepping (r-RESPA; the force kicked every K steps) is a
  symmetric second-order splitting: over an outer step K dt the kick's error, relative to the
  force's own impulse, grows like ``(K dt / tau)^2``, with tau the time in which the long-range
  force on a particle changes. Its fastest part is the nearest pair's (the exact short range of
  P3M), so ``tau = 2a / v``: two spheres at contact distance, closing at the rms relative speed
  ``sqrt(6 T_g)`` and, when they attract, at the speed they gain falling together from afar
  (``sqrt(2 k m / a)``). K is the largest divisor of ``integration.record_every`` with
  ``K dt <= sqrt(tolerance) tau``, and around a central body no more than the limit
  :meth:`~granjax.scenes.scene.Scene.advise` sets. In the ch. 4 gas (T_g = 9.5e-5 m^2/s^2,
  t_c = 1 ms, dt = t_c/50, record_every 250) this gives K = 50 at 1e-3, where the measured
  energy error of an elastic run is 1.1e-5 against 6.3e-6 at K = 1 (K = 125: 6.5e-5).
  K is chosen from the first state: a gas that heats up later (a collapsing self-gravitating
  one) should have ``every`` set by hand.
"""

import math

import numpy as np

from granjax.registry import AutoSettings

# seconds per ordered pair of the direct sum (N^2 pairs a step; the periodic minimum-image sum
# at N = 5832, benchmarks/results/thesis_step.json, 2-core AVX2 host)
_DIRECT_PAIR_SECONDS = 1.0e-9


def needs_choice(scene):
    """True when the scene leaves its long-range method or outer step to granjax."""
    lr = scene.long_range
    return lr.method == "auto" or (lr.method != "none" and lr.every == 0)


def resolved(scene, positions, masses):
    """``scene`` with its long-range method and ``every`` chosen (see the module doc) on the
    first member's ``positions`` [N, 3] and the long-range charges ``masses`` [N]; unchanged
    when it chose both itself."""
    if not needs_choice(scene):
        return scene
    lr = scene.long_range
    tolerance = getattr(lr.settings, "tolerance", AutoSettings.tolerance)
    reasons = []
    values = {}
    if lr.method == "auto":
        method, keys, why = _method(scene, positions, masses, lr.settings)
        values.update(method=method, **keys)
        reasons.append(why)
    if lr.every == 0:
        every, why = _every(scene, masses, tolerance)
        values["every"] = every
        reasons.append(why)
    values["chosen"] = "; ".join(reasons)
    return scene.replace(long_range=values)


def _method(scene, positions, masses, settings):
    keys = {"tolerance": settings.tolerance, "precision": settings.precision}
    if scene.boundary.kind == "periodic":
        return "p3m", keys, f"p3m at tolerance {settings.tolerance:g} (a periodic box: the accurate periodic sum)"
    from granjax.forces.p3m import modelled_seconds

    n = len(positions)
    direct = _DIRECT_PAIR_SECONDS * n * n
    modelled = modelled_seconds(positions, scene.box, settings.tolerance, precision=settings.precision)
    if direct <= modelled:
        return "direct", {"precision": settings.precision}, (
            f"direct (exact; modelled {1e3 * direct:.3g} ms a step against the P3M's {1e3 * modelled:.3g} ms)")
    return "p3m", keys, (f"p3m at tolerance {settings.tolerance:g} (modelled {1e3 * modelled:.3g} ms a step "
                         f"against the direct sum's {1e3 * direct:.3g} ms)")


def _every(scene, masses, tolerance):
    p, lr = scene.particles, scene.long_range
    time_step = scene.time_step
    speed_squared = 6.0 * p.temperature
    if lr.coupling > 0.0:  # attraction: the speed a pair gains falling together from afar
        speed_squared += 2.0 * lr.coupling * float(np.max(masses)) / p.radius
    tau = 2.0 * p.radius / math.sqrt(speed_squared) if speed_squared > 0.0 else math.inf
    limit = math.sqrt(tolerance) * tau
    bound = f"sqrt({tolerance:g}) x 2a/v = {limit:.3g} s"
    if scene.central_body is not None and lr.coupling:
        ring_limit = scene.outer_step_limit()
        if ring_limit < limit:
            limit, bound = ring_limit, f"a quarter contact time and eq 5.9 at contact, {ring_limit:.3g} s"
    record_every = scene.integration.record_every
    within = [k for k in range(2, record_every + 1) if record_every % k == 0 and k * time_step <= limit * (1 + 1e-9)]
    every = max(within, default=1)  # K = 1 (every step) when no longer outer step is within the bound
    return every, f"every = {every} (K dt = {every * time_step:.3g} s <= {bound}; a divisor of record_every)"


__all__ = ["needs_choice", "resolved"]
