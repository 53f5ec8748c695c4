"""The barrier from liquid-state theory, with no fitted parameter, beside the elastic sweeps.

The thesis fits its correction for repulsion, g(2a)/g0(2a) = exp(-delta x)(1 + epsilon x^2)
(eqs 4.25-4.26, six parameters over the densities of Table 4.2). Here the Ornstein-Zernike
equation for charged hard spheres in a neutralising background (granjax.theory.liquid) predicts
it from nu and x alone, closure by closure, and every prediction is set beside the measured sweep
(experiments/results/barrier_sweep_full: N = 1000, x to 25, three replicas, the collision-rate
route f_E/f0_E of eq 4.23 with its Poisson error), the thesis's fit and the Debye-Hueckel barrier
exp(-x/(1 + kappa 2a)), in standard errors per point. Also:

* delta and epsilon of Table 4.2 predicted: eq 4.25 fitted to the theory's curve at the sweep's
  points with the sweep's weights;
* appendix C on the theory's g(r): the structural route of eq 4.23 (g(r) binned, a straight line
  through [1, 1.4] diameters, its value at contact) applied to each closure's g(r) reads
  g_C(2a) != g(2a); g_C(2a)/g(2a) of HNC beside the sweep's structural route over its collision
  route, point by point (where the sweep recorded both);
* one closure parameter at a time fitted through the differentiable solver: the packing of the
  RHNC hard-sphere bridge and the strength s of the BPGG Coulomb bridge, with optax (L-BFGS on
  the chi^2 of the points; its error from the chi^2 curvature), beside their zero-parameter
  values (the gas's own volume fraction; s = 15/8).

    python -m experiments.barrier_theory [--quick] [--out experiments/out/barrier_theory]

Quick: the two lower densities, HNC and RHNC, the sweep's points and a 6-point curve, no bridge
fit. Full: the four densities and all closures, a 26-point curve, the bridge fit per density.
No simulation runs here: the measured points are the recorded sweep's.
"""

import json
import math
import pathlib
import time
from functools import partial

import h5py
import jax
import jax.numpy as jnp
import numpy as np
import optax

import granjax
from experiments.barrier_sweep import measurable_points, structural_route
from experiments.common import machine_line, main_for, save_figure, write_results
from granjax import theory
from granjax.runtime.host import configure_cpu, machine
from granjax.studies import fitting
from granjax.theory import liquid

SWEEP = pathlib.Path(__file__).parent / "results" / "barrier_sweep_full" / "barrier_sweep.h5"
DENSITIES = (0.010, 0.038, 0.076, 0.152)
# the thesis-size repulsive cooling runs (experiments/repulsive_cooling.py --thesis-size)
COOLING = pathlib.Path(__file__).parent / "results" / "repulsive_cooling_thesis"
COOLING_PREDICTION = "thesis eq 4.25+4.26"  # the fitted barrier's prediction, stored beside the records
# the attractive cooling runs and their clustering onsets (experiments/attractive_cooling.py)
ATTRACTIVE = pathlib.Path(__file__).parent / "results" / "attractive_cooling"
PHASE_DENSITIES = (0.005, 0.01, 0.02, 0.038, 0.076, 0.114, 0.152, 0.2)


def _sweep(nu, path):
    with h5py.File(path, "r") as f:
        group = f[f"nu_{nu}"]
        shaped = {key: group[key][()] for key in group if key != "signed_x_design"}
        signed = group["signed_x_design"][()]
    return shaped, signed


def sweep_points(nu, path=SWEEP):
    """The measured repulsive points at one density: (x [P], f_E/f0_E [P], error [P]) of the
    points the sweep's own fits take (measurable, x > 0), and its x = 0 point (ratio, error)."""
    shaped, signed = _sweep(nu, path)
    x, measurable, ratio, error = measurable_points(shaped, signed)
    keep = measurable & (signed > 0)
    zero = measurable & (signed == 0)
    return x[keep], ratio[keep], error[keep], (float(ratio[zero][0]), float(error[zero][0]))


def sweep_routes(nu, path=SWEEP):
    """Eq 4.23's two routes at the sweep's measurable points with x >= 0 at one density: (x [P],
    the structural route over the collision route, g_C(2a)/g(2a) [P] (appendix C's extrapolated
    contact value over the one the collisions count), and its standard error [P])."""
    shaped, signed = _sweep(nu, path)
    x, measurable, ratio, error = measurable_points(shaped, signed)
    route = structural_route(shaped, ratio, error)
    if not route:  # a sweep that predates the structural route
        return None
    keep = measurable & (signed >= 0)
    structural, structural_error = np.asarray(route["contact_ratio"]), np.asarray(route["contact_error"])
    quotient = structural / ratio
    # first-order propagation, in absolute terms (the extrapolation turns negative at large x)
    quotient_error = np.hypot(structural_error / ratio, quotient * error / ratio)
    return x[keep], quotient[keep], quotient_error[keep]


def bin_averages(r, g, edges):
    """[B] what a pair histogram with bins ``edges`` [B+1] measures of a g(r) known on a grid
    ``r`` (same length unit): its averages over the bins weighted by the shell volume, r^2."""
    fine = np.linspace(edges[0], edges[-1], 200 * (len(edges) - 1) + 1)
    weight = fine**2
    which = np.minimum(np.searchsorted(edges, fine, side="right") - 1, len(edges) - 2)
    return np.bincount(which, np.interp(fine, r, g) * weight) / np.bincount(which, weight)


def appendix_c_contact(r, g, bin_width=0.05, fit_range=(1.0, 1.4)):
    """What appendix C's extrapolation (:func:`granjax.analysis.observables.contact_value`) reads
    from a g(r) known on a grid (r in diameters): the :func:`bin_averages`, a straight line
    through them over ``fit_range``, its value at contact."""
    edges = np.arange(fit_range[0], fit_range[1] + 0.5 * bin_width, bin_width)
    slope, intercept = np.polyfit(0.5 * (edges[1:] + edges[:-1]), bin_averages(r, g, edges), 1)
    return slope * fit_range[0] + intercept


def structural_bias(nu, x, closure="hnc"):
    """The theory's g_C(2a)/g(2a) [P] at couplings ``x``: appendix C's extrapolated contact value
    of the closure's g(r) over its exact contact value (NaN where no solution)."""
    charged = jax.vmap(lambda c: liquid.pair_correlation(nu, c, closure=closure))(jnp.asarray(x, float))
    r, g = np.asarray(charged.r[0]), np.asarray(charged.g)
    bias = np.array([appendix_c_contact(r, row) for row in g]) / np.asarray(charged.contact)
    return np.where(np.asarray(charged.residual) < 1e-9, bias, np.nan)


@partial(jax.jit, static_argnums=0)
def _ratios(closure, nu, x, packing, strength):
    """g(2a)/g0(2a) [P] and the OZ residuals [P] at couplings ``x`` [P], compiled once per closure
    and length (a process that compiled a program per call would run out of memory mappings)."""
    bridge = dict(closure=closure, bridge_packing=packing, bridge_strength=strength)
    charged = jax.vmap(lambda c: liquid.pair_correlation(nu, c, **bridge))(x)
    neutral = liquid.pair_correlation(nu, 0.0 * nu, ramp=1, **bridge)
    return charged.contact / neutral.contact, charged.residual


def predictions(nu, x, closure):
    """g(2a)/g0(2a) [P] of one closure at the couplings ``x`` (NaN where the OZ iteration finds no
    solution), in one vmapped solve, with the closure's zero-parameter bridge."""
    ratio, residual = _ratios(closure, *(jnp.asarray(v, float) for v in (nu, x, nu, liquid.BPGG_STRENGTH)))
    return np.where(np.asarray(residual) < 1e-9, np.asarray(ratio), np.nan)


def pulls(model, ratio, error):
    """(model - data)/error per point, and the summary: chi^2/P, max |pull|, points solved."""
    pull = (np.asarray(model) - ratio) / error
    solved = np.isfinite(pull)
    return pull, {"chi2_per_point": float(np.mean(pull[solved] ** 2)) if solved.any() else None,
                  "max_abs_pull": float(np.max(np.abs(pull[solved]))) if solved.any() else None,
                  "solved": int(solved.sum()), "points": int(pull.size)}


# closure: (the bridge parameter fitted, its value from the unconstrained variable p, p at the
# zero-parameter value given nu, the range the value may take); the strength is kept in the
# closure's range [1, 3]
BRIDGE_FITS = {"rhnc": ("packing", jnp.exp, jnp.log, (0.0, 0.5)),
               "bpgg": ("strength", lambda p: 1.0 + 2.0 * jax.nn.sigmoid(p),
                        lambda nu: jnp.log((liquid.BPGG_STRENGTH - 1.0) / (3.0 - liquid.BPGG_STRENGTH)) + 0.0 * nu,
                        (1.0, 3.0))}


def at_bound(closure, value):
    """Whether a fitted bridge parameter ran to within 1 % of the edge of its range, where the
    chi^2 has no minimum inside and the curvature gives no error."""
    low, high = BRIDGE_FITS[closure][3]
    return bool(min(value - low, high - value) < 0.01 * (high - low))


def fit_bridge(closure, nu, x, ratio, error, iterations=12):
    """One bridge parameter of ``closure`` (:data:`BRIDGE_FITS`) fitted to the measured ratios
    through the differentiable solver, from its zero-parameter value: (value, error from the
    chi^2 curvature, chi^2 at the best value)."""
    name, value_of, start, _ = BRIDGE_FITS[closure]
    nu, x, ratio, error = (jnp.asarray(v, float) for v in (nu, x, ratio, error))

    def chi2(p):
        bridge = {"packing": nu, "strength": jnp.asarray(liquid.BPGG_STRENGTH), name: value_of(p)}
        model, _ = _ratios(closure, nu, x, bridge["packing"], bridge["strength"])
        return jnp.sum(((model - ratio) / error) ** 2)

    optimizer = optax.lbfgs()

    @jax.jit
    def step(parameter, state):
        value, grad = optax.value_and_grad_from_state(chi2)(parameter, state=state)
        updates, state = optimizer.update(grad, state, parameter, value=value, grad=grad, value_fn=chi2)
        return optax.apply_updates(parameter, updates), state

    parameter = jnp.asarray(start(nu))
    state = optimizer.init(parameter)
    for _ in range(iterations):
        parameter, state = step(parameter, state)
    slope = jax.jit(jax.grad(chi2))
    delta = 1e-3
    curvature = (float(slope(parameter + delta)) - float(slope(parameter - delta))) / (2 * delta)
    # chi^2/2 curvature in p -> error of p (Delta chi^2 = 1), carried to the value by its slope
    spread = abs(float(jax.grad(value_of)(parameter))) * math.sqrt(2.0 / curvature) if curvature > 0 else math.inf
    return float(value_of(parameter)), spread, float(jax.jit(chi2)(parameter))


def box_edge(number, nu):
    """The periodic box's edge in diameters holding ``number`` spheres at volume fraction nu."""
    return (number * math.pi / (6.0 * nu)) ** (1.0 / 3.0)


def jeans_coupling(number, nu):
    """The box's Jeans threshold, x_J = -(2 pi/L)^2/(4 pi rho) (rho = 6 nu/pi per diameter^3):
    where the longest wave of an uncorrelated gas becomes unstable."""
    return -((2.0 * math.pi / box_edge(number, nu)) ** 2) / (4.0 * math.pi * 6.0 * nu / math.pi)


def measured_onsets(folder=ATTRACTIVE):
    """The clustering onsets of the attractive cooling runs: [(nu, N, restitution, x(0), m T_g/E_e
    at the onset)] (NaN: no onset in the run), N read from each density's run."""
    numbers = {}
    for path in [folder / "attractive_cooling.json", *sorted(folder.glob("nu_*/attractive_cooling.json"))]:
        with h5py.File(path.with_suffix(".h5"), "r") as f:
            nu = json.loads(f.attrs["scene"])["particles"]["volume_fraction"]
        numbers[nu] = json.loads(path.read_text())["number"]
    onsets = []
    for key, value in json.loads((folder / "attractive_cooling_onsets.json").read_text()).items():
        if key == "machine":
            continue
        fields = dict(part.split("=") for part in key.split())
        nu = float(fields["nu"])
        onsets.append((nu, numbers[nu], float(fields["r"]), float(fields["x0"]), float(value)))
    return onsets


def attractive_side(quick):
    """The clustering phase diagram in (nu, m T_g/E_e) for the runs' box: the box's bare Jeans
    threshold and the OZ's (HNC), Jeans over the hard-sphere S(2 pi/L)
    (:func:`granjax.theory.liquid.clustering_threshold`), at ``PHASE_DENSITIES`` (quick: the
    runs' densities), beside the measured onsets."""
    onsets = measured_onsets()
    number = onsets[0][1]
    densities = sorted({o[0] for o in onsets} | (set() if quick else set(PHASE_DENSITIES)))
    line = {nu: {"box": box_edge(number, nu), "jeans": -1.0 / jeans_coupling(number, nu),
                 "oz": liquid.clustering_threshold(nu, box_edge(number, nu))} for nu in densities}
    return {"number": number, "line": {f"{nu:g}": v for nu, v in line.items()},
            "onsets": [{"volume_fraction": nu, "number": n, "restitution": r, "x0": x0, "measured": value,
                        "jeans": line[nu]["jeans"], "oz": line[nu]["oz"]} for nu, n, r, x0, value in onsets]}


def cooling_with_theory(folder, factor):
    """Fig 4.14 with the theory's barrier: the energy ODE (eq 4.18) of every charged member of a
    thesis-size cooling run (``folder/repulsive_cooling.h5``) with ``factor(x)`` in place of
    eqs 4.25-4.26, from the member's own T_g(0). Returns its members' final E_kin over this
    prediction and over the fitted barrier's, with x(0) and x at the end."""
    with h5py.File(folder / "repulsive_cooling.h5", "r") as f:
        scene = granjax.Scene.from_dict(json.loads(f.attrs["scene"]))
        time_s, strength, x0 = f["time"][()], f["strength"][()], f["x0"][()]
        energy, temperature = f["records/kinetic_energy"][()], f["records/temperature"][()]
        fitted = [f[f"predictions/member{m}/{COOLING_PREDICTION}"][-1] for m in range(len(x0))]
    p = scene.particles
    contact = np.asarray(theory.contact_energy(strength, p.mass, p.radius))
    members = []
    for m in np.flatnonzero(x0 > 0):
        curve = theory.cooling_curve(time_s, float(temperature[m, 0]), scene.contact.restitution, mass=p.mass,
                                     radius=p.radius, volume_fraction=p.volume_fraction, number=p.number,
                                     contact_energy=float(contact[m]), correction=factor)
        members.append({"x0": float(x0[m]), "x_end": float(contact[m] / (p.mass * temperature[m, -1])),
                        "over_theory": float(energy[m, -1] / curve.kinetic_energy[-1]),
                        "over_fitted_barrier": float(energy[m, -1] / fitted[m])})
    return {"number": p.number, "volume_fraction": p.volume_fraction, "duration_s": float(time_s[-1]),
            "members": members}


def run(out, quick=False):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    densities = DENSITIES[:2] if quick else DENSITIES
    closures = ("hnc", "rhnc") if quick else liquid.CLOSURES
    curve_x = np.linspace(0.0, 25.0, 6 if quick else 26)
    numbers = {"machine": machine(), "quick": quick, "densities": {}}
    for nu in densities:
        x, ratio, error, zero = sweep_points(nu)
        entry = {"x": x.tolist(), "ratio": ratio.tolist(), "error": error.tolist(), "x0_ratio": zero, "closures": {}}
        delta, epsilon = theory.barrier_fit_parameters(nu)
        references = {"thesis eq 4.25/4.26": theory.quadratic_barrier_correction(x, delta, epsilon),
                      "Debye-Hueckel": theory.screened_correction(x, nu)}
        for name, model in references.items():
            entry[name] = {"prediction": np.asarray(model).tolist(), **pulls(model, ratio, error)[1]}
        for closure in closures:
            model = predictions(nu, x, closure)
            pull, summary = pulls(model, ratio, error)
            curve = predictions(nu, curve_x, closure)
            solved = np.isfinite(model)
            predicted = None
            if solved.sum() >= 3:
                fit = fitting.fit_quadratic_barrier(x[solved], model[solved], error[solved])
                predicted = {k: fit.parameters[k] for k in ("delta", "epsilon")}
            # the same with the theory scaled by the sweep's own x = 0 point (its shared offset)
            rescaled = pulls(model * zero[0], ratio, error)[1]
            entry["closures"][closure] = {"prediction": model.tolist(), "pull": pull.tolist(), **summary,
                                          "rescaled": rescaled, "curve": curve.tolist(),
                                          "predicted_delta_epsilon": predicted}
        routes = sweep_routes(nu)
        if routes is not None:
            route_x, route, route_error = routes
            bias = structural_bias(nu, route_x)
            entry["structural_route"] = {"x": route_x.tolist(), "measured": route.tolist(),
                                         "error": route_error.tolist(), "hnc": bias.tolist(),
                                         **pulls(bias, route, route_error)[1]}
        if not quick:
            entry["bridge_fits"] = {}
            for closure, (name, *_) in BRIDGE_FITS.items():
                best, spread, chi2 = fit_bridge(closure, nu, x, ratio, error)
                bound = at_bound(closure, best)
                entry["bridge_fits"][closure] = {"parameter": name, "value": best, "at_bound": bound,
                                                 "error": None if bound else spread, "chi2_per_point": chi2 / len(x)}
        numbers["densities"][str(nu)] = entry
    numbers["curve_x"] = curve_x.tolist()
    # Fig 4.14 with the HNC barrier (HNC: the closure solved at every x of the sweeps)
    factor = liquid.barrier_correction(0.076, closure="hnc", max_coupling=25.0, points=11 if quick else 26)
    numbers["cooling"] = {folder.name: cooling_with_theory(folder, factor)
                          for folder in sorted(COOLING.glob("N*")) if (folder / "repulsive_cooling.h5").exists()}
    numbers["attractive"] = attractive_side(quick)
    numbers["wall_seconds"] = time.perf_counter() - start
    write(out, numbers)
    return numbers


def write(out, numbers):
    tmp = out / "barrier_theory.h5.tmp"
    with h5py.File(tmp, "w") as f:
        f.attrs["machine"] = json.dumps(numbers["machine"])
        f["curve_x"] = numbers["curve_x"]
        for nu, entry in numbers["densities"].items():
            group = f.create_group(f"nu_{nu}")
            for key in ("x", "ratio", "error"):
                group[key] = entry[key]
            for closure, values in entry["closures"].items():
                group[f"{closure}/prediction"] = values["prediction"]
                group[f"{closure}/curve"] = values["curve"]
    tmp.replace(out / "barrier_theory.h5")
    write_results(out / "barrier_theory.json", numbers, indent=1)
    plot(out / "barrier_theory.png", numbers)
    plot_clustering(out / "barrier_theory_clustering.png", numbers["attractive"])
    (out / "barrier_theory.md").write_text(summary(numbers))


def plot(path, numbers):
    import matplotlib.pyplot as plt

    densities = numbers["densities"]
    fig, axes = plt.subplots(1, len(densities), figsize=(4.2 * len(densities), 3.8), squeeze=False)
    x_curve = np.asarray(numbers["curve_x"])
    for ax, (nu, entry) in zip(axes[0], densities.items()):
        ax.errorbar(entry["x"], entry["ratio"], entry["error"], fmt="ko", ms=3, label="sweep f_E/f0_E")
        for closure, values in entry["closures"].items():
            ax.semilogy(x_curve, values["curve"], label=closure.upper())
        nu_value = float(nu)
        delta, epsilon = theory.barrier_fit_parameters(nu_value)
        ax.semilogy(x_curve, theory.quadratic_barrier_correction(x_curve, delta, epsilon), "k--", label="thesis 4.25/4.26")
        ax.semilogy(x_curve, theory.screened_correction(x_curve, nu_value), "k:", label="Debye-Hueckel")
        ax.set(title=f"nu = {nu}", xlabel="x = E_b/(m T_g)", ylabel="g(2a)/g0(2a)", ylim=(1e-3, 1.2))
    axes[0][0].legend(fontsize=7)
    save_figure(fig, path)


def plot_clustering(path, attractive):
    """The clustering phase diagram: m T_g/E_e against nu, the gas clustering below the lines."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    nu = np.array([float(k) for k in attractive["line"]])
    ax.plot(nu, [v["jeans"] for v in attractive["line"].values()], "k:", label="box's Jeans threshold")
    ax.plot(nu, [v["oz"] for v in attractive["line"].values()], "b-", label="Jeans x S_HS(2 pi/L) (OZ, HNC)")
    for r in sorted({o["restitution"] for o in attractive["onsets"]}):
        points = [(o["volume_fraction"], o["measured"]) for o in attractive["onsets"] if o["restitution"] == r]
        ax.plot(*zip(*points), "o", label=f"measured onset, r = {r:.2f}")
    ax.set(xscale="log", xlabel="volume fraction nu", ylabel="m T_g / E_e at the onset",
           title=f"Clustering of an attracting gas, N = {attractive['number']}")
    ax.legend(fontsize=7)
    save_figure(fig, path)


def _table(header, rows):
    """Markdown table lines: ``header`` cells, then one line per row of cells."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def _agreement(values, rescaled=False):
    values = values["rescaled"] if rescaled else values
    if values["chi2_per_point"] is None:
        return "no solution"
    solved = "" if rescaled else f" ({values['solved']}/{values['points']})"
    return f"{values['chi2_per_point']:.1f}, {values['max_abs_pull']:.1f}{solved}"


def summary(numbers):
    densities = numbers["densities"]
    closures = list(next(iter(densities.values()))["closures"])
    references = ["thesis eq 4.25/4.26", "Debye-Hueckel"]
    lines = ["# The barrier from the Ornstein-Zernike equation (beyond the thesis; eqs 4.19, 4.25-4.26)", "",
             f"Mode: {'quick' if numbers['quick'] else 'full'}; {machine_line(numbers['machine'])}; "
             f"{numbers['wall_seconds']:.0f} s. Measured: the elastic sweep of experiments/barrier_sweep.py "
             "(full mode, N = 1000, its fitted points, f_E/f0_E with Poisson errors). Theory: granjax.theory.liquid, "
             "64 points a diameter to 32 diameters, no fitted parameter.", "",
             "Agreement with the sweep per density: chi^2 per point and the largest |pull| (standard errors), "
             "points solved / points.", ""]
    lines += _table(["nu"] + closures + references,
                    [[nu] + [_agreement(e["closures"][c]) for c in closures] + [_agreement(e[r]) for r in references]
                     for nu, e in densities.items()])
    lines += ["", "The same with each closure scaled by the sweep's own x = 0 ratio (the offset that the Enskog "
              "normalisation gives every point; the x = 0 point's own error ignored):", ""]
    lines += _table(["nu"] + closures, [[nu] + [_agreement(e["closures"][c], rescaled=True) for c in closures]
                                        for nu, e in densities.items()])
    lines += ["", "delta and epsilon of eq 4.25 predicted (eq 4.25 fitted to each closure's curve at the sweep's "
              "points and weights) beside the thesis's Table 4.2:", ""]

    def predicted(values):
        p = values["predicted_delta_epsilon"]
        return "-" if p is None else f"{p['delta']:.3f}, {p['epsilon']:.4f}"

    lines += _table(["nu", "thesis delta, epsilon"] + closures,
                    [[nu, "{delta}, {epsilon}".format(**theory.THESIS_TABLE_4_2[float(nu)])]
                     + [predicted(e["closures"][c]) for c in closures] for nu, e in densities.items()])
    if any("bridge_fits" in e for e in densities.values()):
        lines += ["", "One closure parameter at a time fitted through the differentiable solver (optax L-BFGS on "
                  "chi^2): the packing of the RHNC hard-sphere bridge (zero-parameter value nu) and the strength s "
                  "of the BPGG Coulomb bridge (zero-parameter value 15/8; s = 1 is HNC, the fit kept in [1, 3]):", ""]
        lines += _table(["nu", "closure", "fitted", "chi^2 per point (fitted)", "chi^2 per point (zero-parameter)"],
                        [[nu, closure, f"{fit['parameter']} = {fit['value']:.3f} "
                          + ("(at the edge of its range)" if fit["at_bound"] else f"+- {fit['error']:.3f}"),
                          f"{fit['chi2_per_point']:.1f}", f"{e['closures'][closure]['chi2_per_point']:.1f}"]
                         for nu, e in densities.items() for closure, fit in e.get("bridge_fits", {}).items()])
    if any("structural_route" in e for e in densities.values()):
        lines += ["", "Appendix C on the theory's g(r): the structural route of eq 4.23 (g(r) binned by 0.05 "
                  "diameters, a line through [1, 1.4] diameters, its value at contact) reads g_C(2a), not g(2a). "
                  "Measured: the sweep's structural route over its collision route per point (replicas' scatter and "
                  "Poisson errors combined); theory: HNC's g_C(2a)/g(2a). x, measured, HNC:", ""]
        lines += _table(["nu", "points (x: measured, HNC)", "chi^2 per point, max abs pull"],
                        [[nu, "; ".join(f"{x:.3g}: {m:.3f} +- {e:.3f}, {t:.3f}" for x, m, e, t in
                                        zip(*(d["structural_route"][k] for k in ("x", "measured", "error", "hnc")))),
                          _agreement(d["structural_route"])] for nu, d in densities.items() if "structural_route" in d])
    if numbers.get("cooling"):
        lines += ["", "Fig 4.14 with the theory's barrier: the final kinetic energy of each charged member of the "
                  "thesis-size cooling runs (experiments/repulsive_cooling.py --thesis-size, nu = 0.076, "
                  "r = 0.85) over the eq 4.18 prediction with the HNC g(2a)/g0(2a) (no fitted parameter), "
                  "beside the same over the prediction with the thesis's fitted eqs 4.25-4.26:", ""]
        lines += _table(["N", "t [s]", "x(0)", "x(end)", "E_kin / HNC prediction", "E_kin / eq 4.25-4.26 prediction"],
                        [[str(c["number"]), f"{c['duration_s']:.1f}", f"{m['x0']:.4g}", f"{m['x_end']:.3g}",
                          f"{m['over_theory']:.3f}", f"{m['over_fitted_barrier']:.3f}"]
                         for c in numbers["cooling"].values() for m in c["members"]])
        lines += ["", "A ratio above 1: the gas kept more energy than predicted (it collided less often than "
                  "the barrier used predicts)."]
    if numbers.get("attractive"):
        a = numbers["attractive"]
        lines += ["", f"The attractive side (x < 0): the clustering phase diagram of a periodic box of N = {a['number']} "
                  "(barrier_theory_clustering.png), as m T_g/E_e = -1/x, the gas clustering below a line. Theory: the "
                  "box's Jeans threshold (no correlations), and the same times the hard-sphere structure factor at "
                  "the box's longest wave, S_HS(2 pi/L) from HNC (granjax.theory.clustering_threshold: the "
                  "random-phase approximation about the uncharged fluid, first order in x). Measured: the onsets of "
                  "the attractive cooling runs (experiments/attractive_cooling.py, minimum-image direct sum), the "
                  "m T_g/E_e where the collision rate leaves the two-particle prediction (single runs).", ""]
        lines += _table(["nu", "box L [2a]", "Jeans", "Jeans x S_HS (OZ)", "measured onsets (r: value)"],
                        [[nu, f"{v['box']:.3g}", f"{v['jeans']:.3g}", f"{v['oz']:.3g}",
                          ", ".join(f"{o['restitution']:.2f}: {o['measured']:.3g}" for o in a["onsets"]
                                    if f"{o['volume_fraction']:g}" == nu) or "-"]
                         for nu, v in a["line"].items()])
        lines += ["", "The equations' own instability with the attraction in (HNC in a box whose waves longer than L "
                  "are dropped) is not given: it depends on the k grid (its unstable wave sits at the first k points "
                  "above 2 pi/L and moves with them; x_c changed by 13-24 % when the grid was doubled in length at "
                  "nu = 0.01, 0.076, 0.152), which we trace to the sharp cut, so only the first-order line is "
                  "reported."]
    zero = {nu: e["x0_ratio"] for nu, e in numbers["densities"].items()}
    lines += ["", "Reading: a pull > 0 means the theory predicts more collisions than measured. Every closure "
              "is normalised by its own uncharged contact value, the sweep by the Enskog rate with "
              "Carnahan-Starling's g0; the sweep's x = 0 points sit at "
              + ", ".join(f"{v[0]:.3f} +- {v[1]:.3f} (nu = {nu})" for nu, v in zero.items())
              + ", the offset every x > 0 point shares. The measured gas has the minimum-image direct sum, "
              "the theory a neutralising background (the periodic Ewald-type system).", ""]
    return "\n".join(lines)


def main(argv=None):
    configure_cpu()
    main_for(__doc__, "barrier_theory", run, argv)


if __name__ == "__main__":
    main()
