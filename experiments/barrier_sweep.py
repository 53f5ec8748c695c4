"""Effective barriers from elastic sweeps: Tables 4.2 (Fits 3, 4) and 4.3, eq 4.26, Figs 4.12, 4.13, 4.24.

For each density one vmapped elastic ensemble over interaction strengths, repulsive and
attractive (order parameter x = E/(m T_g) chosen at the initial temperature, measured at
equilibrium), and independent replicas; the collision-rate route of eq 4.23 gives f_E/f0_E per
member with its Poisson error, and the structural route g(2a)/g0(2a) (appendix C's extrapolation
of g(r) in the production snapshots) is set beside it. optax fits, on the replicas combined, give alpha (eq 4.21), its
linear-regime value alpha_b (x <= 1), beta, gamma (eq 4.24 with alpha = 1) and delta, epsilon
(eq 4.25) per density, alpha_e of the
attractive eq 4.31 (x <= 0.15, homogeneous), and the six parameters of eq 4.26 over all
densities; each error is given twice, from the Hessian and from a bootstrap over the replicas.
All beside the thesis's numbers and the parameter-free Debye-Hueckel barrier.

    python -m experiments.barrier_sweep [--quick] [--method direct|p3m|hlc] [--out experiments/out/barrier_sweep]

Quick: N = 216, x in {0, 0.5, 1, 2, 3, 4.5} repulsive and {0.05, 0.1, 0.15} attractive, two
replicas, 3 production blocks of 5000 steps, f0_E t_c = 0.015.
Full: N = 1000, x up to 25 and 0.15, three replicas, 4 production blocks after at most 10
equilibration blocks (31-66 min per density on this 2-core machine); points where a replica counts
fewer than 10 collisions, or is still drifting when equilibration ends, or whose replicas disagree
beyond their Poisson errors (chi^2 above its 99 % quantile), or where an attractive gas collides
more than 5 sigma above the two-particle 2 - exp(-x) (a cluster, not the homogeneous gas eq 4.31
describes), are reported but not fitted.

``--method`` picks the long-range sum: ``direct`` (default, the minimum image), ``p3m`` (the true
periodic sum at 1e-3) or ``hlc`` (the thesis's own method, monopoles, H = 2, the inner cut-off
sphere). With p3m and hlc the production must also be stationary in the collision rate itself:
production is the last 4 NVE blocks, and while some member's rate differs between the halves of
them by more than the family-wise 1 % bound (:func:`granjax.studies.sweep.rate_trend`, 3.66
standard errors for 39 members), the oldest block is dropped and one more run (up to 20).
Only the repulsive and neutral members hold production back: an attractive gas that clusters
collides ever more often; its trend is reported and, beyond the bound, keeps the point out of the fits.
HLC heats a strongly repelling elastic gas (``benchmarks/elastic_heating.py``), so with hlc the
production is not NVE: the velocities are rescaled to T_g after every record, as in equilibration.
Each density's data are written to ``OUT/nu_<nu>.h5`` as soon as it is measured, and a
rerun with the same mode reads them instead of simulating again (a killed run resumes by density).

Both modes kick the 1/r force every 50 steps (impulse multiple time stepping, K dt = t_c): at
nu = 0.152, x up to 25, over 4000 steps the total energy stays within 7e-7 (K = 1: 4e-6, set by
the contacts), T_g agrees with K = 1 to 6e-4 and every collision count to 1, at 1/20 of the cost. The
equilibration rescales velocities to the initial temperature (``thermalize``), so x lands at its
design value instead of saturating near 10 as the random start's pair energy heats the gas.
"""

import json
import pathlib
import time
from dataclasses import dataclass, replace

import h5py
import numpy as np
import scipy.stats

import granjax
from experiments.common import machine_line, main_for, save_figure, write_results
from granjax import theory
from granjax.analysis import observables
from granjax.runtime.host import configure_cpu, machine
from granjax.studies import fitting, sweep

DENSITIES = (0.010, 0.038, 0.076, 0.152)
BOOTSTRAP = 200
MIN_COLLISIONS = 10
# the recorded results, best first: the full mode (N = 1000, x to 25), then the quick mode
RECORDED = tuple(pathlib.Path(__file__).parent / "results" / name / "barrier_sweep.json"
                 for name in ("barrier_sweep_full", "barrier_sweep"))


def recorded_fit(volume_fraction, *names, paths=RECORDED):
    """Values of the named fitted parameters (e.g. "delta", "epsilon", "alpha_e") at
    ``volume_fraction`` from the first recorded results of this experiment that have them all,
    or None where none do."""
    for path in paths:
        if path.exists():
            entry = json.loads(path.read_text())["densities"].get(str(volume_fraction), {})
            if all(isinstance(entry.get(name), dict) for name in names):
                return tuple(entry[name]["value"] for name in names)
    return None


@dataclass(frozen=True)
class Design:
    number: int  #: N
    replicas: int
    production_blocks: int
    signed_x: np.ndarray  #: design x = E/(m T_g): > 0 repulsive, < 0 attractive
    long_range_every: int  #: steps between 1/r kicks (multiple time stepping)
    thermalize: bool  #: equilibrate at the initial temperature (sweep.equilibrium_sweep)
    drift_tolerance: float
    stationary: bool = False  #: drop blocks until the collision rate has no trend (sweep.rate_trend)
    thermostat: bool = False  #: rescale to T_g in production too (a method that heats the gas: HLC)


# the long-range sums a sweep may use (--method); p3m and hlc also test the rate's stationarity
METHODS = {
    "direct": {"method": "direct"},
    "p3m": {"method": "p3m", "tolerance": 1e-3},
    "hlc": {"method": "hlc", "levels": 2, "order": "m", "near_field": "sphere"},
}


def design(quick, method="direct", production_blocks=None):
    """The sweep's :class:`Design` by mode and method; ``production_blocks`` overrides the mode's."""
    stationary = method != "direct"
    # HLC heats a strongly repelling elastic gas by ~8 % of T_g per collision time
    # (benchmarks/elastic_heating.py): its NVE production never becomes stationary
    thermostat = method == "hlc"
    if production_blocks is not None:
        return replace(design(quick, method), production_blocks=production_blocks)
    if quick:
        return Design(216, 2, 3, np.array([0.0, 0.5, 1.0, 2.0, 3.0, 4.5, -0.05, -0.1, -0.15]), 50, False, 0.02,
                      stationary, thermostat)
    # the pair-energy drift of a block-mean at N = 1000 and x ~ 8 is ~1.5 % of the kinetic energy
    # from noise alone (measured at N = 216: 3 %), hence a 5 % equilibrium criterion
    return Design(1000, 3, 4, np.array([0.0, 1, 2, 4, 6, 9, 12, 16, 20, 25, -0.05, -0.1, -0.15]), 50, True, 0.05,
                  stationary, thermostat)


def elastic_scene(nu, number, long_range_every, records_per_block=25, method="direct"):
    """The sweeps' elastic gas: N spheres at volume fraction nu, t_c = 1e-3 s, the long-range sum
    ``method`` (:data:`METHODS`) kicked every ``long_range_every`` steps (its strength set per
    member), records every 200 steps, at the temperature where f0_E t_c = 0.015 at every density
    (the same contact-time-to-flight ratio keeps the overlaps comparable)."""
    scene = granjax.Scene().replace(
        particles={"number": number, "volume_fraction": nu, "seed": 21},
        contact={"contact_time": 1e-3},
        long_range={**METHODS[method], "strength": -1e-30, "every": long_range_every},
        integration={"record_every": 200, "records_per_block": records_per_block})
    p = scene.particles
    unit = float(theory.enskog_frequency(p.number / p.box_side**3, p.radius, 1.0, nu))
    return scene.replace(particles={"temperature": (0.015 / 1e-3 / unit) ** 2})


def strengths_for(scene, coupling):
    """k [m^3 kg^-1 s^-2] that gives the order parameter x = E/(m T_g) at the scene's
    temperature: k = -2 a x m T_g / c^2 with c = m (k < 0 repels, x > 0)."""
    p = scene.particles
    return -2.0 * p.radius * np.asarray(coupling, float) * p.temperature / p.mass


def measure(nu, quick, method="direct", production_blocks=None):
    """The sweep at one density: (scene, per-replica ratios [R, P], signed design x [P], seconds)."""
    plan = design(quick, method, production_blocks)
    signed, replicas = plan.signed_x, plan.replicas
    scene = elastic_scene(nu, plan.number, plan.long_range_every, method=method)
    p = scene.particles
    start = time.perf_counter()
    bound = sweep.stationary_bound(replicas * signed.size) if plan.stationary else None
    # an attractive member's trend does not hold production back: a gas that clusters collides ever
    # more often and would run out the dropped blocks (measurable_points excludes it as a cluster,
    # or as not stationary where a homogeneous gas still trends)
    held = None if bound is None else np.tile(np.where(signed < 0, np.inf, bound), replicas)
    result = sweep.equilibrium_sweep(scene, strengths_for(scene, signed),
                                     replicas=replicas, production_blocks=plan.production_blocks,
                                     thermalize=plan.thermalize, thermostat=plan.thermostat,
                                     drift_tolerance=plan.drift_tolerance,
                                     max_equilibration_blocks=10, strict=False, stationary_sigma=held)
    ratio = sweep.collision_ratio(scene, result)
    shaped = {key: getattr(ratio, key).reshape(replicas, signed.size)  # members: replicas outermost
              for key in ("order_parameter", "ratio", "error", "collisions")}
    shaped["equilibrated"] = result.equilibrated(plan.drift_tolerance).reshape(replicas, signed.size)
    if plan.stationary:
        # a member with a trend beyond the bound when the dropped blocks ran out is not stationary
        shaped["rate_trend"] = result.rate_trend.reshape(replicas, signed.size)
        shaped["stationary"] = (np.abs(result.rate_trend) <= bound).reshape(replicas, signed.size)
        shaped["blocks_dropped"] = np.full((replicas, signed.size), result.blocks_dropped)
    shaped["contact_ratio"] = contact_ratios(result.snapshots, p.box_side, p.radius, nu).reshape(replicas, signed.size)
    return scene, shaped, signed, time.perf_counter() - start


def contact_ratios(snapshots, box, radius, nu):
    """[M] eq 4.23's structural route, g(2a)/g0(2a), of each member from its production snapshots
    [S, M, N, 3] (appendix C's extrapolation, :func:`granjax.analysis.observables.contact_value`)."""
    g0 = float(theory.g0_contact(nu))
    return np.array([float(observables.contact_value(snapshots[:, m], box, radius)) / g0
                     for m in range(snapshots.shape[1])])


STATIONARITY = ("rate_trend", "stationary", "blocks_dropped")


def measured(path, nu, quick, method="direct", production_blocks=None):
    """((per-replica arrays, signed design x), seconds) at one density: read from ``path`` when an
    earlier run of the same mode, method and production length wrote it, else measured and
    written there atomically."""
    blocks = design(quick, method, production_blocks).production_blocks
    keys = ("order_parameter", "ratio", "error", "collisions", "equilibrated")
    if path.exists():
        with h5py.File(path, "r") as f:
            # files from before --method are the direct sum's
            same = (bool(f.attrs["quick"]) == quick and f.attrs.get("method", "direct") == method
                    and int(f.attrs.get("production_blocks", design(quick).production_blocks)) == blocks)
            if same:
                # the g(2a) route came later: files written before it are read without it
                shaped = {key: f[key][()] for key in keys + ("contact_ratio",) + STATIONARITY if key in f}
                return (shaped, f["signed_x_design"][()]), float(f.attrs["wall_seconds"])
    _, shaped, signed, wall = measure(nu, quick, method, production_blocks)
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs.update(quick=quick, wall_seconds=wall, volume_fraction=nu, method=method, production_blocks=blocks,
                       machine=json.dumps(machine()))
        f["signed_x_design"] = signed
        for key in keys + ("contact_ratio",) + STATIONARITY:
            if key in shaped:
                f[key] = shaped[key]  # [replica, point]
    tmp.replace(path)
    print(f"nu = {nu}: {wall:.0f} s", flush=True)
    return (shaped, signed), wall


def replica_scatter(ratio, error):
    """[P] chi^2 of the replicas [R, P] about their inverse-variance mean (R - 1 degrees of freedom)."""
    with np.errstate(divide="ignore", invalid="ignore"):  # a point without collisions: NaN, not fitted
        weight = 1.0 / np.asarray(error) ** 2
        mean = np.sum(ratio * weight, axis=0) / np.sum(weight, axis=0)
        return np.sum((ratio - mean) ** 2 * weight, axis=0)


def structural_route(shaped, collision_ratio, collision_error):
    """Eq 4.23's g(2a)/g0(2a) beside the collision route f_E/f0_E: the replicas' mean, its standard
    error from their scatter, and the difference in combined standard errors ({} where the data
    predate the structural route)."""
    if "contact_ratio" not in shaped:
        return {}
    contact = np.asarray(shaped["contact_ratio"])
    mean, error = contact.mean(axis=0), contact.std(axis=0, ddof=1) / np.sqrt(contact.shape[0])
    pull = (mean - collision_ratio) / np.hypot(error, collision_error)
    return {"contact_ratio": mean.tolist(), "contact_error": error.tolist(), "route_pull": pull.tolist()}


def measurable_points(shaped, signed):
    """The points the fits may take, at one density: (mean x [P], the mask of measurable points
    [P], the replicas' combined ratio [P] and its error [P])."""
    x = shaped["order_parameter"].mean(axis=0)
    ratio, error = shaped["ratio"], shaped["error"]
    # a point where some replica counted fewer than MIN_COLLISIONS has no usable Poisson error (at
    # nu = 0.010 and x = 25 the factor is ~1e-8): it is reported, not fitted
    measurable = (shaped["collisions"] >= MIN_COLLISIONS).all(axis=0)
    # a member still drifting when the equilibration budget ran out is reported, not fitted, and so
    # is one whose collision rate still had a trend when the dropped blocks ran out
    measurable &= np.asarray(shaped.get("equilibrated", True)).all(axis=0)
    measurable &= np.asarray(shaped.get("stationary", True)).all(axis=0)
    # so is a point whose replicas scatter beyond their Poisson errors (chi^2 over the replicas above
    # its 99 % quantile): its gases are not stationary (measured at x >= 16: slow relaxation)
    measurable &= replica_scatter(ratio, error) <= scipy.stats.chi2.ppf(0.99, ratio.shape[0] - 1)
    combined, combined_error = (np.asarray(v) for v in fitting.combine_replicas(ratio, error))
    # only homogeneous attractive gases are fitted: screening makes |E_eff| < |E_e| (eq 4.29), so a
    # homogeneous gas collides no more often than two particles do, 2 - exp(-x); more than 5 sigma
    # above that is a cluster (measured: f/f0 = 2.4-75 where the box's Jeans threshold is passed)
    measurable &= ~((signed < 0) & (combined - np.asarray(theory.attractive_correction(x)) > 5.0 * combined_error))
    return x, measurable, combined, combined_error


def fits(shaped, signed):
    """Per-density fits on the replicas combined, each with Hessian and bootstrap errors."""
    ratio, error = shaped["ratio"], shaped["error"]
    x, measurable, combined, _ = measurable_points(shaped, signed)
    repulsive, attractive = (signed > 0) & measurable, (signed < 0) & measurable
    linear_regime = repulsive & (signed <= 1.0)

    def fit(fn, keep):
        result = fn(x[keep], ratio[:, keep], error[:, keep], bootstrap=BOOTSTRAP)
        return result, {name: {"value": value, "error": result.errors[name],
                               "bootstrap_error": result.bootstrap_errors[name]}
                        for name, value in result.parameters.items()}

    linear, alpha = fit(fitting.fit_linear_barrier, repulsive)
    _, alpha_b = fit(fitting.fit_linear_barrier, linear_regime)
    _, beta_gamma = fit(fitting.fit_power_barrier, repulsive)
    quadratic, delta_epsilon = fit(fitting.fit_quadratic_barrier, repulsive)
    attraction, alpha_e = fit(fitting.fit_attractive_linear, attractive)
    return {"alpha": alpha["alpha"], "alpha_b": alpha_b["alpha"], "beta": beta_gamma["beta"],
            "gamma": beta_gamma["gamma"], "delta": delta_epsilon["delta"],
            "epsilon": delta_epsilon["epsilon"], "alpha_e": alpha_e["alpha"],
            "quality_linear": linear.quality(x[repulsive], combined[repulsive]).tolist(),
            "quality_quadratic": quadratic.quality(x[repulsive], combined[repulsive]).tolist(),
            "quality_attractive": attraction.quality(x[attractive], combined[attractive]).tolist(),
            "fitted": measurable.tolist()}


def run(out, quick=False, densities=DENSITIES, method="direct", production_blocks=None):
    """Measure (or read, see :func:`measured`) every density in ``densities``, fit, write."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data, walls = {}, {}
    for nu in densities:
        data[nu], walls[nu] = measured(out / f"nu_{nu}.h5", nu, quick, method, production_blocks)
    numbers = analyse(data, walls, quick, method, production_blocks)
    write(out, numbers, data)
    return numbers


def refit(out):
    """Redo the fits, tables and plot from the HDF5 data of an earlier run in ``out`` (no simulation):
    ``python -c "from experiments.barrier_sweep import refit; refit('experiments/results/barrier_sweep')"``."""
    out = pathlib.Path(out)
    previous = json.loads((out / "barrier_sweep.json").read_text())
    densities = [float(nu) for nu in previous["densities"]]
    with h5py.File(out / "barrier_sweep.h5", "r") as f:
        data = {nu: ({key: value[()] for key, value in f[f"nu_{nu}"].items() if key != "signed_x_design"},
                     f[f"nu_{nu}/signed_x_design"][()]) for nu in densities}
    walls = {nu: previous["densities"][str(nu)]["wall_seconds"] for nu in densities}
    numbers = analyse(data, walls, previous["quick"], previous.get("method", "direct"), previous.get("production_blocks"))
    write(out, numbers, data)
    return numbers


def analyse(data, walls, quick, method="direct", production_blocks=None):
    """Every fit of the sweeps {nu: (per-replica arrays [R, P], signed design x [P])}."""
    blocks = design(quick, method, production_blocks).production_blocks
    numbers = {"quick": quick, "method": method, "production_blocks": blocks, "bootstrap_samples": BOOTSTRAP,
               "densities": {}}
    for nu, (shaped, signed) in data.items():
        combined, combined_error = (np.asarray(v) for v in fitting.combine_replicas(shaped["ratio"], shaped["error"]))
        x = shaped["order_parameter"].mean(axis=0)
        screened = np.where(signed >= 0, theory.screened_correction(x, nu), np.nan)
        numbers["densities"][str(nu)] = {
            "signed_x_design": signed.tolist(), "x": x.tolist(), "ratio": combined.tolist(),
            "error": combined_error.tolist(), "replica_ratios": shaped["ratio"].tolist(),
            "collisions": shaped["collisions"].tolist(), "wall_seconds": walls[nu],
            "screened_ratio": screened.tolist(), **fits(shaped, signed), **structural_route(shaped, combined, combined_error),
            **({"rate_trend": shaped["rate_trend"].tolist(), "blocks_dropped": int(shaped["blocks_dropped"].max())}
               if "rate_trend" in shaped else {})}
    # eq 4.26: every repulsive point of every density, replicas combined; once with all six
    # parameters free (the thesis's fit), once with a0 = delta(0) = 1, the two-particle limit
    used = {nu: (data[nu][1] > 0) & np.asarray(numbers["densities"][str(nu)]["fitted"]) for nu in data}
    points = [[np.asarray(numbers["densities"][str(nu)][key])[used[nu]] for key in ("x", "ratio", "error")]
              for nu in data]
    xs, ys, es = (np.concatenate(column) for column in zip(*points))
    nus = np.concatenate([np.full(int(np.sum(used[nu])), nu) for nu in data])
    for key, fixed in (("eq_4_26", None), ("eq_4_26_dilute_limit", {"a0": 1.0})):
        try:
            fit = fitting.fit_barrier_densities(xs, nus, ys, es, fixed=fixed)
            numbers[key] = {"parameters": fit.parameters, "errors": fit.errors, "undetermined": list(fit.undetermined),
                            "chi2_per_dof": fit.chi2 / fit.dof}
        except np.linalg.LinAlgError as error:  # a Hessian that is not finite
            numbers[key] = {"failed": str(error)}
    return numbers


QUICK_CAVEATS = (
    "our x range is narrower (quick mode x <= 4.5; the thesis goes to 25), so epsilon, which acts at large x, is "
    "weakly determined, and so are the parameters b1, c1 of eq 4.26 that carry its density dependence; our "
    "temperatures are hotter relative to the contact time (f0 t_c = 0.015) and N smaller. The attractive signal at "
    "x <= 0.15 is at most alpha_e x ~ 10 %, against ~3 % Poisson errors per point in quick mode: alpha_e is "
    "determined to a few tenths only. With the quick mode's two replicas a bootstrap has only three distinct "
    "resamples and understates the error; there the Hessian error is the one to read.")
FULL_CAVEATS = (
    "our temperatures are hotter relative to the contact time (f0 t_c = 0.015), and each gas is equilibrated at "
    "its design temperature (velocities rescaled until the pair energy stops drifting) before an NVE production "
    "(with HLC, which heats the gas, a rescaled one), while the thesis lets an NVE run find T_g(inf). Points whose ratio is so small that a replica counts fewer "
    f"than {MIN_COLLISIONS} collisions (low densities, large x), or whose replicas scatter beyond their Poisson "
    "errors (not yet stationary: at x >= 16 the structure relaxes slower than the pair-energy criterion tells), are "
    "listed but not fitted, so there the fits rest on a narrower x range than the thesis's.")


METHOD_LABELS = {"direct": "minimum-image direct sum", "p3m": "P3M at 1e-3 (the true periodic sum)",
                 "hlc": "HLC, monopoles, H = 2, inner cut-off sphere (the thesis's method; velocities rescaled to "
                        "T_g after every record in production too, since HLC heats a strongly repelling gas)"}


STATIONARY_CAVEAT = (
    " Here production was also moved on until the collision rate itself had no trend between the halves of "
    "the window (the stationarity section above); a point still beyond the bound when the dropped blocks ran out "
    "is listed but not fitted.")


def _pm(entry, digits=3):
    return (f"{entry['value']:.{digits}f} +- {entry['error']:.{digits}f} "
            f"(bs {entry['bootstrap_error']:.{digits}f})")


def write(out, numbers, data):
    tmp = out / "barrier_sweep.h5.tmp"
    with h5py.File(tmp, "w") as f:
        f.attrs["quick"] = numbers["quick"]
        f.attrs["method"] = numbers["method"]
        f.attrs["machine"] = json.dumps(machine())
        for nu, (shaped, signed) in data.items():
            g = f.create_group(f"nu_{nu}")
            g["signed_x_design"] = signed
            for key, value in shaped.items():
                g[key] = value  # [replica, point]
    tmp.replace(out / "barrier_sweep.h5")
    write_results(out / "barrier_sweep.json", numbers)
    mode = ("quick" if numbers["quick"] else "full") + f", {numbers['production_blocks']} production blocks"
    lines = ["# Effective barriers from elastic sweeps (Tables 4.2, 4.3, eq 4.26, Figs 4.12, 4.13, 4.24)", "",
             f"Mode: {mode}; {machine_line(machine())}; {METHOD_LABELS[numbers['method']]}, collision-rate route of eq 4.23 (f_E/f0_E, Poisson errors), "
             f"replicas combined by inverse-variance weighting. Errors: Hessian +- and, in brackets, the standard "
             f"deviation over {numbers['bootstrap_samples']} bootstrap resamples of the replicas (bs).", "",
             "## Repulsion (Table 4.2)", "",
             "| nu | alpha (4.21) | thesis Fit 3 / Fit 1 | beta, gamma (4.24) | thesis Fit 2 | delta (4.25) | "
             "thesis delta | epsilon | thesis epsilon | max abs(ln(data/DH))/sigma |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for nu in data:
        d = numbers["densities"][str(nu)]
        t = theory.THESIS_TABLE_4_2[nu]
        keep = (np.asarray(d["signed_x_design"]) >= 0) & np.asarray(d["fitted"])
        ratio = np.asarray(d["ratio"])[keep]
        pulls = np.abs(np.log(ratio / np.asarray(d["screened_ratio"])[keep])) / (np.asarray(d["error"])[keep] / ratio)
        lines.append(f"| {nu} | {_pm(d['alpha'])} | {t['alpha_3']} / {t['alpha_1']} | {_pm(d['beta'])}, "
                     f"{_pm(d['gamma'])} | {t['beta']}, {t['gamma']} | {_pm(d['delta'])} | "
                     f"{t['delta']} | {_pm(d['epsilon'], 4)} | {t['epsilon']} | {pulls.max():.2f} |")
    lines += ["", "## Linear regime, repulsion and attraction (Table 4.3)", "",
              "| nu | alpha_b (4.21, x <= 1) | thesis alpha_b | alpha_e (4.31, x <= 0.15) | thesis alpha_e |",
              "|---|---|---|---|---|"]
    for nu in data:
        d = numbers["densities"][str(nu)]
        t = theory.THESIS_TABLE_4_3[nu]
        lines.append(f"| {nu} | {_pm(d['alpha_b'])} | {t['alpha_b'] if t['alpha_b'] is not None else '-'} | "
                     f"{_pm(d['alpha_e'])} | {t['alpha_e'] if t['alpha_e'] is not None else '-'} |")
    trends = [nu for nu in data if "rate_trend" in numbers["densities"][str(nu)]]
    if trends:
        lines += ["", "## Stationarity of the collision rate", "",
                  "Trend = the second half's collisions minus the first's over sqrt(their sum), per member "
                  "(standard normal for a stationary rate); production was moved on by dropping its oldest block "
                  "until every member's trend lay within the family-wise 1 % bound.", "",
                  "| nu | bound | largest abs(trend) | blocks dropped |", "|---|---|---|---|"]
        for nu in trends:
            d = numbers["densities"][str(nu)]
            trend = np.abs(np.asarray(d["rate_trend"]))
            lines.append(f"| {nu} | {sweep.stationary_bound(trend.size):.2f} | {trend.max():.2f} | "
                         f"{d['blocks_dropped']} |")
    routes = [nu for nu in data if "contact_ratio" in numbers["densities"][str(nu)]]
    if routes:
        lines += ["", "## Both routes of eq 4.23", "",
                  "g(2a)/g0(2a) by appendix C's extrapolation of g(r) over r/2a in [1, 1.4] (production snapshots; "
                  "error: the replicas' scatter) beside f_E/f0_E (collision count; Poisson). pull = difference in "
                  "combined standard errors; fitted: whether the point enters the fits above (a point without "
                  "collisions has no f_E/f0_E).", "",
                  "| nu | design x | x | f_E/f0_E | g(2a)/g0(2a) | pull | fitted |", "|---|---|---|---|---|---|---|"]
        for nu in routes:
            d = numbers["densities"][str(nu)]
            for design_x, x, ratio, error, contact, contact_error, pull, fitted in zip(
                    d["signed_x_design"], d["x"], d["ratio"], d["error"], d["contact_ratio"], d["contact_error"],
                    d["route_pull"], d["fitted"]):
                collision = f"{ratio:.4f} +- {error:.4f}" if np.isfinite(pull) else "-"
                lines.append(f"| {nu} | {design_x:g} | {x:.3f} | {collision} | {contact:.4f} +- {contact_error:.4f} | "
                             + (f"{pull:+.1f}" if np.isfinite(pull) else "-") + f" | {'yes' if fitted else 'no'} |")
    for key, title in (("eq_4_26", "Eq 4.26 over all densities, six parameters free"),
                       ("eq_4_26_dilute_limit", "Eq 4.26 with a0 = delta(0) = 1 fixed (the two-particle limit)")):
        g = numbers[key]
        lines += ["", f"{title}: " + (
            ", ".join(f"{k} = {v:.3f} +- {g['errors'][k]:.3f} (thesis {theory.THESIS_BARRIER_FIT[k]})"
                      for k, v in g["parameters"].items()) + f"; chi2/dof = {g['chi2_per_dof']:.2f}"
            + (f"; not determined by these data (flat directions of chi^2): {', '.join(g['undetermined'])}"
               if g["undetermined"] else "")
            if "parameters" in g else f"not determined ({g['failed']})")]
    lines += [
        "", "DH: the Debye-Hueckel barrier exp(-x/(1 + 2 sqrt(6 nu x))), no fitted parameter; the last column is the "
        "largest deviation from it in standard errors.", "",
        "Where we differ from the thesis: " + (QUICK_CAVEATS if numbers["quick"] else FULL_CAVEATS)
        + (STATIONARY_CAVEAT if trends else "")]
    (out / "barrier_sweep.md").write_text("\n".join(lines) + "\n")
    plot(out / "barrier_sweep.png", numbers)


def plot(path, numbers):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (rep, att, quality, both, routes) = plt.subplots(1, 5, figsize=(26, 4.5))
    top = max(max(d["x"]) for d in numbers["densities"].values())
    xx, small = np.linspace(0, top, 100), np.linspace(0, 0.16, 50)
    rep.semilogy(xx, np.exp(-xx), "k-", label="exp(-x), nu -> 0")
    att.plot(small, 2 - np.exp(-small), "k-", label="2 - exp(-x), nu -> 0")
    lowest, attractive_top = 1.0, 1.2
    for i, nu in enumerate(float(nu) for nu in numbers["densities"]):
        d = numbers["densities"][str(nu)]
        signed = np.asarray(d["signed_x_design"])
        x, ratio, error = (np.asarray(d[k]) for k in ("x", "ratio", "error"))
        fitted = np.asarray(d["fitted"])
        keep, pull = signed >= 0, signed < 0
        for ax, shown, marker in ((rep, keep, "o"), (att, (signed == 0) | pull, "s")):
            for used, face in ((fitted, f"C{i}"), (~fitted, "none")):  # open: reported, not fitted
                ax.errorbar(x[shown & used], ratio[shown & used], error[shown & used], fmt=marker, color=f"C{i}",
                            mfc=face, label=f"nu = {nu}" if face != "none" else None)
        rep.semilogy(xx, theory.screened_correction(xx, nu), "-", color=f"C{i}", lw=1)
        delta, epsilon = theory.barrier_fit_parameters(nu)
        rep.semilogy(xx, theory.quadratic_barrier_correction(xx, delta, epsilon), ":", color=f"C{i}", lw=1)
        att.plot(small, theory.attractive_linear_correction(small, d["alpha_e"]["value"]), "--", color=f"C{i}", lw=1)
        quality.plot(x[fitted & (signed > 0)], d["quality_quadratic"], "o-", color=f"C{i}", label=f"repulsive nu = {nu}")
        quality.plot(x[fitted & pull] * 20, d["quality_attractive"], "s--", color=f"C{i}", alpha=0.6)
        signed_x = np.where(signed < 0, -x, x)
        order = np.argsort(signed_x)
        both.errorbar(signed_x, ratio, error, fmt="o", ms=3, color=f"C{i}", label=f"nu = {nu}")
        alpha_e, delta_eps = d["alpha_e"]["value"], (d["delta"]["value"], d["epsilon"]["value"])
        curve = np.where(signed_x[order] < 0, theory.attractive_linear_correction(-signed_x[order], alpha_e),
                         theory.quadratic_barrier_correction(np.abs(signed_x[order]), *delta_eps))
        both.plot(signed_x[order], curve, "--", color=f"C{i}", lw=1)
        lowest = min(lowest, ratio[ratio > 0].min())
        attractive_top = np.max(np.append((ratio + error)[pull & fitted], attractive_top))
        if "contact_ratio" in d:
            routes.errorbar(ratio, d["contact_ratio"], d["contact_error"], xerr=error, fmt="o", ms=3, color=f"C{i}",
                            label=f"nu = {nu}")
    for ax in (rep, both):  # the two-particle exp(-x) would stretch the axis to 1e-11
        ax.set_ylim(bottom=lowest / 3)
    att.set_ylim(0.95, 1.05 * attractive_top)  # a clustered gas (f/f0 up to ~75, not fitted) is off the scale
    rep.set(xlabel="x = E_b/(m T_g(inf))", ylabel="f_E/f0_E", title="repulsion; solid: DH, dotted: thesis eq 4.26")
    att.set(xlabel="x = E_e/(m T_g(inf))", ylabel="f_E/f0_E", title="attraction (Fig 4.24); dashed: our eq 4.31 fits")
    quality.axhline(1, color="k", lw=0.8)
    quality.set(xlabel="x (repulsive, circles); 20 x (attractive, squares)", ylabel="q = data / fit",
                title="fit quality (Figs 4.13, 4.24 right)")
    ss = np.linspace(-0.3, top, 200)
    both.semilogy(ss, np.where(ss < 0, 2 - np.exp(ss), np.exp(-np.abs(ss))), "k-", label="two particles")
    both.set(xlabel="E/(m T_g(inf)): attraction < 0 < repulsion", ylabel="g(2a)/g0(2a) = f_E/f0_E",
             title="Fig 4.26: our correction factors (dashed: our fits)")
    highest = max(max(d["ratio"]) for d in numbers["densities"].values())
    routes.loglog([lowest, highest], [lowest, highest], "k-", lw=0.8, label="equal")
    routes.set(xlabel="f_E/f0_E (collision rate)", ylabel="g(2a)/g0(2a) (appendix C extrapolation)",
               title="both routes of eq 4.23")
    for ax in (rep, att, quality, both, routes):
        ax.legend(fontsize=7)
    save_figure(fig, path)


def main(argv=None):
    def options(parser):
        parser.add_argument("--method", choices=sorted(METHODS), default="direct",
                            help="the long-range sum (see the module docstring)")
        parser.add_argument("--production-blocks", type=int, default=None,
                            help="NVE blocks counted per member (default: the mode's, 4 in full mode); more reach "
                                 "larger x, where a replica counts too few collisions")

    main_for(__doc__, "barrier_sweep", run, argv, options)


if __name__ == "__main__":
    configure_cpu()
    main()
