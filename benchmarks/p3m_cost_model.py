"""Where P3M's cost-model constants come from: measured seconds of candidate structures, fitted.

:func:`granjax.forces.p3m.candidates` orders structures by modelled seconds: per short-range
slot (``27 N capacity``), per point of the FFT grid and, periodic, per cloud node (``N p^3``).
For the hard-sphere gas at nu = 0.076 (periodic, and the open cube between walls) at each N,
this times the cheapest few candidates of every setting (jitted, median of ``--repeats`` after
warm-up), fits the constants by non-negative least squares on relative residuals (:func:`fit`), and reports
for each (N, setting) whether the model's cheapest was the fastest measured, and the time lost
when not, with the module's constants and the fitted ones. The candidates are those the
module's constants rank cheapest, so a refit is best checked by rerunning with the new ones.

    python -m benchmarks.p3m_cost_model [--sizes 5832 10000] [--repeats 3] [--per-setting 4]
"""

import importlib
import json
import math

import jax.numpy as jnp
import numpy as np
from scipy.optimize import nnls

from benchmarks.longrange import configuration
from benchmarks.timing import arguments, machine, median_time
from granjax.runtime.host import configure_cpu

# the module, not the function of the same name that granjax.forces exports
p3m = importlib.import_module("granjax.forces.p3m")


def _features(structure, n):
    """(slots, FFT points, cloud nodes) of one evaluation: the cost model's regressors."""
    cloud = n * structure.cloud if structure.periodic else 0
    return [27 * n * structure.capacity, math.prod(structure.fft_shape), cloud]


def measure(sizes, repeats, per_setting):
    rows = []
    for periodic in (True, False):
        settings = p3m.PERIODIC_SETTINGS if periodic else tuple((3, *row) for row in p3m.SETTINGS)
        for number in sizes:
            positions, box, *_ = configuration("periodic" if periodic else "open", number)
            box = tuple(float(b) for b in box)
            x, c = jnp.asarray(positions), jnp.ones(number)
            for order, a, kappa, _ in settings:
                for modelled, structure in p3m.candidates(positions, box, a, kappa, periodic=periodic,
                                                          order=order)[:per_setting]:
                    seconds, _ = median_time(lambda s=structure: p3m.compiled(s)(x, c, 1.0), repeats)
                    rows.append({"periodic": periodic, "N": number, "setting": [order, a, kappa],
                                 "cells": structure.cells[0], "mesh": structure.fft_shape[0],
                                 "capacity": structure.capacity, "features": _features(structure, number),
                                 "modelled_seconds": modelled, "seconds": seconds})
                    print(json.dumps(rows[-1]), flush=True)
                p3m.compiled.cache_clear()
    return rows


def fit(rows):
    """Non-negative constants {periodic: [slot, FFT point, cloud node]} minimising the relative
    residuals of modelled against measured seconds. Both boundaries run the same short-range
    code, so the slot constant comes from the open fit (whose two regressors are well apart)
    and is held there for the periodic one, where alone it came out 0 (its slots and cloud
    nodes both grow with N and the fit could trade one for the other)."""
    def solve(periodic, columns, fixed):
        chosen = [r for r in rows if r["periodic"] == periodic]
        features = np.array([r["features"] for r in chosen], float)
        seconds = np.array([r["seconds"] for r in chosen])
        rest = 1.0 - features @ fixed / seconds
        constants, _ = nnls(features[:, columns] / seconds[:, None], rest)
        full = fixed.copy()
        full[columns] = constants
        return full

    open_constants = solve(False, [0, 1], np.zeros(3))
    return {False: open_constants, True: solve(True, [1, 2], np.array([open_constants[0], 0.0, 0.0]))}


def picks(rows, constants):
    """Per (boundary, N, setting): the measured time of the model's pick over the fastest measured."""
    groups = {}
    for r in rows:
        groups.setdefault((r["periodic"], r["N"], tuple(r["setting"])), []).append(r)
    out = []
    for (periodic, number, setting), group in groups.items():
        model = [float(np.dot(constants[periodic], g["features"])) for g in group]
        pick = group[int(np.argmin(model))]
        fastest = min(g["seconds"] for g in group)
        out.append({"periodic": periodic, "N": number, "setting": list(setting),
                    "pick_over_fastest": pick["seconds"] / fastest})
    return out


def main(argv=None):
    args, out = arguments(__doc__, [5832, 10000], argv, extra=lambda parser: parser.add_argument(
        "--per-setting", type=int, default=4))
    rows = measure(args.sizes, args.repeats, args.per_setting)
    current = {True: np.array([p3m._PAIR_SECONDS, p3m._FFT_SECONDS, p3m._CLOUD_SECONDS]),
               False: np.array([p3m._PAIR_SECONDS, p3m._MESH_SECONDS, 0.0])}
    fitted = fit(rows)
    report = {"machine": machine(), "rows": rows,
              "constants": {"current": {str(k): v.tolist() for k, v in current.items()},
                            "fitted": {str(k): v.tolist() for k, v in fitted.items()}},
              "picks_current": picks(rows, current), "picks_fitted": picks(rows, fitted)}
    for name in ("picks_current", "picks_fitted"):
        loss = [p["pick_over_fastest"] for p in report[name]]
        print(name, f"median {np.median(loss):.3f}, worst {max(loss):.3f}")
    print("fitted [slot, FFT point, cloud node] seconds:", {k: v.tolist() for k, v in fitted.items()})
    (out / "p3m_cost_model.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    configure_cpu()
    main()
