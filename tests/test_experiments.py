"""The thesis-size experiments' pipelines in CI (their quick forms) and the validation table."""

import json
import pathlib
import time

import h5py
import numpy as np

import granjax
from experiments import common, cost_scaling, repulsive_cooling, validation
from granjax import theory
from granjax.io.h5md import read_records

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_validation_page_renders_its_file():
    """docs/validation.md's table is exactly the render of the committed validation.json, every
    entry has every field, and each agreement_sigma is (granjax - thesis)/uncertainty."""
    rows = json.loads((ROOT / "experiments/results/validation.json").read_text())
    assert rows and all(set(r) == set(validation.FIELDS) for r in rows)
    page = (ROOT / "docs/validation.md").read_text()
    table = page.partition(validation.BEGIN)[2].partition(validation.END)[0].strip()
    assert table == validation.render(rows)
    for r in rows:
        if r["agreement_sigma"] is not None:
            assert abs(r["agreement_sigma"] - (r["granjax"] - r["thesis"]) / r["uncertainty"]) < 0.006


def test_validation_file_is_what_the_results_give():
    """Regenerating validation.json from the committed results changes nothing (no stale rows)."""
    committed = json.loads((ROOT / "experiments/results/validation.json").read_text())
    assert validation.collect(ROOT / "experiments/results") == committed


def test_cost_scaling_quick(tmp_path):
    """Fig 3.9's pipeline at N = 216 and 1000: every method timed or refused with its reason, the
    reported exponents are the slopes of the timed rows, and the direct sum's step costs at least
    twice as much at N = 1000. The pair sum does 21x the work there; even if its time grew only
    linearly, with the per-step overhead (the contacts-only step, ~5% of it) the step would cost
    4.4x. The factor 2 leaves room for a single quick timing on a loaded 2-core machine (CI
    measured 4.1, an exponent 0.92: the exponent itself is a benchmark figure, not asserted)."""
    numbers = cost_scaling.run(tmp_path, quick=True)
    rows = json.loads((tmp_path / "cost_scaling.json").read_text())["rows"]
    assert set(rows) == {"contacts only", "direct", "hlc H=2", "hlc H=3", "p3m tol=1e-3", "p3m tol=1e-3 every 25"}
    assert all("cells" in r["skipped"] and "levels <= 2" in r["skipped"] for r in rows["hlc H=3"].values())
    assert all("seconds_per_step" in r for name in ("direct", "hlc H=2", "p3m tol=1e-3", "p3m tol=1e-3 every 25")
               for r in rows[name].values())
    direct = {int(n): r["seconds_per_step"] for n, r in rows["direct"].items()}
    assert abs(numbers["exponents"]["direct"]["vs_N"] - np.log(direct[1000] / direct[216]) / np.log(1000 / 216)) < 1e-9
    assert direct[1000] > 2.0 * direct[216]
    assert "hlc H=3, N = 216" in (tmp_path / "cost_scaling.md").read_text()


def test_cost_scaling_resumes_only_rows_of_its_own_host(tmp_path):
    """A killed cost_scaling run goes on from its rows file, but rows taken on another host or
    core count are not mixed in: the file is written with this host's machine record, read back
    whole, and refused under another one."""
    partial = tmp_path / "cost_scaling_rows.json"
    row = {"number": 216, "seconds_per_step": 1e-3}
    common.write_results(partial, {"rows": {"direct": {"216": row}}})
    assert cost_scaling.measure([], 1, partial) == {"direct": {216: row}}
    saved = json.loads(partial.read_text())
    partial.write_text(json.dumps({**saved, "machine": {**saved["machine"], "cores_usable": 64}}))
    assert cost_scaling.measure([], 1, partial) == {}


def test_thesis_size_cooling_deepens_and_resumes(tmp_path):
    """Two stages of the checkpointed thesis-size cooling at N = 216: the second continues each
    member's file (one unbroken time axis), and the barrier x(0) = 1.46 (c_b = 2e9) thins the
    collisions against the member without long-range forces as the thesis's effective barrier
    (eq 4.25 with eq 4.26 at nu = 0.076: a factor 0.64) says, within three Poisson standard
    errors of the two counts (~90 and ~60 here); the two-particle exp(-x) = 0.23 is excluded."""
    numbers = repulsive_cooling.run_thesis_size(tmp_path, numbers=(216,), haff_times=(0.02, 0.04),
                                                strengths=(0.0, 2e9))
    walls = json.loads((tmp_path / "walls.json").read_text())
    assert set(walls) == {"N216/member0", "N216/member1"}
    # each member's wall time is booked to the host that spent it (one host here, two sittings)
    for entry in walls.values():
        assert [h["machine"] for h in entry["machines"]] == [granjax.runtime.host.machine()]
        assert abs(entry["machines"][0]["wall_s"] - entry["wall_s"]) < 1e-9 * entry["wall_s"]
    records = [read_records(tmp_path / "N216" / f"member{k}.h5", 216) for k in range(2)]
    for r in records:
        assert np.all(np.diff(r.time) > 0) and r.time[-1] >= 0.04 * 1.76 * 0.95
    without, barrier = (r["collisions"][0, -1] for r in records)
    ratio = barrier / without
    error = ratio * np.sqrt(1.0 / barrier + 1.0 / without)
    delta, epsilon = theory.barrier_fit_parameters(0.076)
    x = repulsive_cooling.setup(False, strengths=(2e9,), number=216)[1][0]
    expected = float(theory.quadratic_barrier_correction(x, delta, epsilon))
    assert abs(ratio - expected) < 3.0 * error
    assert ratio - 3.0 * error > float(theory.repulsive_correction(x))
    assert numbers[216]["duration_s"] == records[0].time[-1]
    # the Arrhenius slope read back from the stage's file is the one its summary reported
    assert np.isfinite(numbers[216]["alpha"])
    np.testing.assert_allclose(repulsive_cooling.recorded_arrhenius_slope(tmp_path / "N216", 10.0),
                               (numbers[216]["alpha"], numbers[216]["alpha_error"]), rtol=1e-12)
    assert (tmp_path / "repulsive_cooling_sizes.png").exists()


def test_barrier_theory_quick(tmp_path):
    """The OZ theory beside the recorded sweep (quick: nu = 0.01 and 0.038, HNC and RHNC): at
    nu = 0.01 HNC predicts every measured point within 3 standard errors with no fitted
    parameter (5 points: were the theory exact, all inside 3 sigma with probability 99 %),
    where the Debye-Hueckel barrier misses by more than 10; the predicted delta lies within
    10 % of the thesis's Table 4.2 value at both densities. Appendix C's extrapolation applied
    to HNC's g(r) reads the contact value within 1.5 % at x = 0 (where g(r) is nearly flat) and
    predicts the sweep's structural route over its collision route within 3 standard errors at
    all 6 points at nu = 0.01 (probability 98 % were the theory exact)."""
    from experiments import barrier_theory

    numbers = barrier_theory.run(tmp_path, quick=True)
    dilute = numbers["densities"]["0.01"]
    assert dilute["closures"]["hnc"]["solved"] == dilute["closures"]["hnc"]["points"]
    assert dilute["closures"]["hnc"]["max_abs_pull"] < 3.0
    assert dilute["Debye-Hueckel"]["max_abs_pull"] > 10.0
    route = dilute["structural_route"]
    assert route["x"][0] == 0.0 and abs(route["hnc"][0] - 1.0) < 0.015
    assert route["solved"] == route["points"] == 6 and route["max_abs_pull"] < 3.0
    for nu, entry in numbers["densities"].items():
        delta = entry["closures"]["hnc"]["predicted_delta_epsilon"]["delta"]
        assert abs(delta / theory.THESIS_TABLE_4_2[float(nu)]["delta"] - 1) < 0.1
    # Fig 4.14 with the HNC barrier on the committed thesis-size cooling runs: HNC predicts more
    # collisions than the sweeps measure at large x, so the gas keeps more energy than it predicts,
    # more than the fitted barrier's prediction allows (differences 4-16 %, against ~1 % statistical
    # errors of a final energy from 2e4-2e5 collisions)
    for run in numbers["cooling"].values():
        for member in run["members"]:
            assert member["over_theory"] > member["over_fitted_barrier"]
    # the attractive side: at nu = 0.076 (N = 216) the OZ's clustering threshold (Jeans over the
    # hard-sphere S(2 pi/L), 3.41) lies within a factor 1.5 of each of the five measured onsets
    # (m T_g/E_e = 2.4-3.1; measured 1.10-1.40), where the bare Jeans threshold (6.0) misses every
    # one by more than a factor 1.7. The factor 1.5 is the onsets' own spread: two runs of one
    # scene that differ only in round-off put an onset a factor 1.28 apart (3.08 and 3.93 at
    # nu = 0.010), and the restitution, which an equilibrium threshold cannot see, moves it by a
    # factor 1.27 at fixed c_e (r = 0.85-0.95)
    onsets = [o for o in numbers["attractive"]["onsets"] if o["volume_fraction"] == 0.076]
    assert len(onsets) == 5
    for o in onsets:
        assert 1.0 / 1.5 < o["oz"] / o["measured"] < 1.5 and o["jeans"] / o["measured"] > 1.7
    assert {"N1000", "N5832"} <= set(numbers["cooling"])
    for name in ("barrier_theory.h5", "barrier_theory.png", "barrier_theory.md"):
        assert (tmp_path / name).exists()


def test_ring_viscous_full_mode_pipeline(tmp_path):
    """Figs 5.9-5.11's full-mode pipeline over a hundredth of an orbit, r = 0.29 with the thesis's
    contacts and with the softened ones: each run checkpointed in its own file and reused on a
    second call; the inelastic ring only loses energy, and -E_kin/E_pot stays within 0.5 -+ e/2
    of bound orbits of eccentricity e (vis-viva). The grains start on circular orbits with random
    velocities of Omega a per component, so e <= 2 |dv|/v_K <= 2 x 4.5 a/R_0 = 0.04 for every
    grain (a 4.5-sigma bound over the 3 x 4728 draws)."""
    from experiments import ring_viscous

    numbers = ring_viscous.run(tmp_path, restitutions=(0.29,), orbits=0.01)
    assert set(json.loads((tmp_path / "walls.json").read_text())) == {"thesis_r0.29", "softened_r0.29"}
    run = numbers["runs"]["0.29"]
    assert run["energy_change_per_orbit"] < 0.0 and run["steps"] >= 0.01 * numbers["kepler_period"] / 0.08 * 0.99
    assert abs(run["virial_min"] - 0.5) < 0.02 and abs(run["virial_max"] - 0.5) < 0.02
    assert numbers["softened"]["0.29"]["softened"]["contact_time"] == 40.0
    again = ring_viscous.run(tmp_path, restitutions=(0.29,), orbits=0.01)  # reuses the finished files
    assert again["runs"]["0.29"]["energy_change_per_orbit"] == run["energy_change_per_orbit"]
    for suffix in ("md", "png", "h5"):
        assert (tmp_path / f"ring_viscous.{suffix}").exists()
    assert "machine" in json.loads((tmp_path / "ring_viscous.json").read_text())


def test_pair_structure_quick(tmp_path):
    """Fig 4.6's pipeline (quick: N = 216, nu = 0.076, x = 0 and 4, 8 snapshots): the measured g(r)
    follows the OZ g(r) at the gas's measured x with no fitted parameter, chi^2 per bin below 2
    over the 60 bins to 4 diameters for HNC and BPGG (the exact theory would give 1 +- 0.18, so
    2 leaves room for the minimum-image sum against the theory's neutralising background), and
    the repulsion lowers the contact value, measured and predicted alike."""
    from experiments import pair_structure

    numbers = pair_structure.run(tmp_path, quick=True)
    neutral, charged = numbers["methods"]["direct"]["members"]
    assert charged["x"] > 3.0 and neutral["x"] == 0.0
    for member in numbers["methods"]["direct"]["members"]:
        for closure in ("hnc", "bpgg"):
            assert member["closures"][closure]["bins"] == 60
            assert member["closures"][closure]["chi2_per_bin"] < 2.0
    assert charged["contact_appendix_c"] < 0.5 * neutral["contact_appendix_c"]
    assert charged["closures"]["hnc"]["contact"] < 0.5 * neutral["closures"]["hnc"]["contact"]
    for name in ("pair_structure.h5", "pair_structure.json", "pair_structure.md", "pair_structure.png"):
        assert (tmp_path / name).exists()


def test_ring_gravity_quick(tmp_path):
    """Figs 5.12-5.15's pipeline (quick: N = 600, 0.02 T_Kep). Every ring stays virialised within
    the vis-viva bound of its start (0.5 -+ 0.02, as for the non-gravitating rings); the inelastic
    rings lose energy; the elastic gravitating ring keeps it to the integrator's error (a 1e-9
    bound on a drift of second order in dt); and kicking self-gravity every 24 steps moves
    positions by far less than a diameter (the impulse splitting errs by O((K dt)^2) on a force
    1e-5 of the tide: < 1e-6 diameters over the check)."""
    from experiments import ring_gravity

    numbers = ring_gravity.run(tmp_path, quick=True)
    for name, run in numbers["runs"].items():
        assert abs(run["virial_min"] - 0.5) < 0.02 and abs(run["virial_max"] - 0.5) < 0.02, name
    assert numbers["runs"]["r0.6_ce0"]["energy_change"] < 0.0 and numbers["runs"]["r0.6_ce-2e5"]["energy_change"] < 0.0
    assert abs(numbers["runs"]["r1.0_ce-2e8"]["energy_change"]) < 1e-9
    assert numbers["kick_check"]["max_position_deviation_diameters"] < 1e-6
    for name in ("ring_gravity.h5", "ring_gravity.md", "ring_gravity.png"):
        assert (tmp_path / name).exists()


def test_ring_methods_quick(tmp_path):
    """Fig 5.5's pipeline (quick: N = 600, 0.01 T_Kep). Over so short a span two runs from one
    state differ to second order in time by the force difference alone: HLC's relative force
    error (7 % for m, 2 % for m+q) on a self-gravity ~1e-4 of the tide keeps m T_g/E_e within 1e-6
    of the direct sum, and the quadrupoles closer than the monopoles alone at both strengths."""
    from experiments import ring_methods

    numbers = ring_methods.run(tmp_path, quick=True)
    for strength in numbers["strengths"].values():
        monopoles, quadrupoles = strength["methods"]["hlc m"], strength["methods"]["hlc m+q"]
        assert monopoles["largest_deviation"] < 1e-6 and quadrupoles["largest_deviation"] < 1e-6
        assert quadrupoles["largest_deviation"] < monopoles["largest_deviation"]
        assert monopoles["parts_at_orbits"] is None and quadrupoles["parts_at_orbits"] is None
    for name in ("ring_methods.h5", "ring_methods.md", "ring_methods.png"):
        assert (tmp_path / name).exists()


class _Interrupted(Exception):
    pass


class _BlockTimes:
    """An on_block with state to checkpoint: the end time of every block; raises after ``stop`` blocks."""

    def __init__(self, stop=None):
        self.time, self.stop = [], stop

    def __call__(self, states, neighbors, block_records, integrator):
        self.time.append(float(states.time[0]))
        if len(self.time) == self.stop:
            raise _Interrupted

    def arrays(self):
        return {"time": np.asarray(self.time)}

    def restore(self, arrays):
        self.time = list(arrays["time"])


def test_cooling_killed_midway_resumes_from_its_checkpoint(tmp_path):
    """A checkpointed cooling run (N = 216, a repulsive and a neutral member, six blocks) killed
    after its third block continues from the checkpoint of that block: its records and its
    on_block's state equal, bit for bit, those of a run never interrupted, and the wall time of
    both sittings is booked."""
    scene, _, strength = repulsive_cooling.setup(True, strengths=(0.0, 2e9))
    scene = scene.replace(integration={"records_per_block": 2})
    whole = _BlockTimes()
    reference, _, _ = repulsive_cooling.simulate_cooling(scene, strength, 0.15, on_block=whole)
    checkpoint = repulsive_cooling.CoolingCheckpoint(tmp_path / "run.ckpt", every_s=0.0)
    try:
        repulsive_cooling.simulate_cooling(scene, strength, 0.15, on_block=_BlockTimes(stop=3), checkpoint=checkpoint)
    except _Interrupted:
        pass
    assert checkpoint.path.exists() and checkpoint.wall_s == 0.0
    resumed_blocks, booked = _BlockTimes(), repulsive_cooling.CoolingCheckpoint(checkpoint.path)
    start = time.perf_counter()
    resumed, _, _ = repulsive_cooling.simulate_cooling(scene, strength, 0.15, on_block=resumed_blocks, checkpoint=booked)
    assert booked.wall_s > time.perf_counter() - start  # the first sitting's seconds up to its checkpoint, too
    assert len(whole.time) == 6 and resumed_blocks.time == whole.time
    np.testing.assert_array_equal(resumed.time, reference.time)
    for name in reference.values:
        np.testing.assert_array_equal(resumed[name], reference[name])


def test_ring_spreading_quick(tmp_path):
    """Figs 5.6-5.8's pipeline (quick: 300 cells, four (alpha, beta) sets). With constant viscosity
    the solver follows Pringle's exact solution within 1e-3 of the peak (a second-order scheme:
    2.9e-4 at this grid, falling as the cell width squared); the flux form conserves mass to
    round-off and keeps tau >= 0. A narrow ring with constant viscosity diffuses as
    d tau/dt = 3 nu d^2 tau/dR^2, so its variance grows by 6 nu t = theta/2 in R_0^2 (theta =
    12 nu t/R_0^2): dV/dtheta = 0.5, corrected at the order of V itself (<= 0.022), hence 3 %.
    With nu* proportional to tau (beta = 1) the viscosity is nowhere above tau_max nu_0, so the ring
    spreads at most tau_max times as fast as with beta = 0 (Fig 5.7)."""
    from experiments import ring_spreading

    numbers = ring_spreading.run(tmp_path, quick=True)
    assert numbers["pringle_max_error_over_peak"] < 1e-3
    for key, entry in numbers["sets"].items():
        assert entry["mass_drift"] < 1e-12 and entry["min_tau"] > -1e-12, key
    free = numbers["sets"]["0.0,0.0"]["slope_dV_dtheta"]
    assert abs(free / 0.5 - 1.0) < 0.03
    with h5py.File(tmp_path / "ring_spreading.h5", "r") as f:
        peak = float(f["alpha_0.0_beta_1.0/md/optical_depth"][0].max())
    assert numbers["sets"]["0.0,1.0"]["slope_dV_dtheta"] < peak * free
    assert (tmp_path / "ring_spreading.png").exists() and (tmp_path / "ring_spreading.md").exists()


def test_ring_timestep_quick(tmp_path):
    """Figs 5.3-5.4's pipeline (quick: 30 ring grains, direct self-gravity). Eq 5.9 at contact with
    the central body gives the thesis's 0.11 s and 6.06 s (to its quoted digits); the advisor
    refuses a_c = 0.001 and accepts 0.02. Dropped from R_0/3, the grain gains
    G M_c (1/(a + a_c) - 3/R_0) per unit mass before it bounces off a_c = 0.02: the ring's kinetic
    energy peaks at 1 + that over its start (0.5 N G M_c/R_0 plus the drop's own), within the
    infall of one record interval (2 % of the gain). With a_c = 0.001 it reaches the point mass:
    the energy rises far past what a bounce off that surface would give (measured 20x) and the
    watchdog stops the run."""
    from experiments import ring_timestep
    from granjax import rings

    numbers = ring_timestep.run(tmp_path, quick=True)
    limits = numbers["contact_limit"]
    assert round(limits["0.001"]["eq_5_9_at_contact"], 2) == 0.11
    assert round(limits["0.02"]["eq_5_9_at_contact"], 2) == 6.06
    assert limits["0.001"]["advisor"].startswith("refused") and limits["0.02"]["advisor"].startswith("accepted")
    scene = rings.thesis_ring(number=30)
    gm, ring_radius, drop = scene.central_parameter, scene.ring_radius, scene.ring_radius / 3.0
    start = 0.5 * scene.number * gm / ring_radius + 0.5 * 0.05**2 * gm / drop
    peak = {radius: 1.0 + gm * (1.0 / (scene.particle_radius + radius) - 1.0 / drop) / start for radius in (0.02, 0.001)}
    bounced, fallen = numbers["runs"]["0.02"], numbers["runs"]["0.001"]
    assert abs(bounced["max_kinetic_ratio"] - peak[0.02]) < 0.02 * (peak[0.02] - 1.0)
    assert bounced["watchdog"] == "ran to the end" and bounced["finite"]
    assert fallen["max_kinetic_ratio"] > 5.0 * peak[0.001]
    assert fallen["watchdog"].startswith("energy watchdog")
    assert (tmp_path / "ring_timestep.png").exists() and (tmp_path / "ring_timestep.md").exists()


def test_haff_quick(tmp_path):
    """Figs 4.3-4.5's pipeline (quick: N = 1000, r = 0.9, two members, f0_E(0) t = 8). The energy
    follows Haff's law (eq 4.16's solution, 1/6 in the denominator) within 3 %: the thesis-size
    run's largest deviation at r = 0.9 is 2.1 %, from the soft contacts and the Sonine correction,
    not from statistics. Eq 4.14 as printed (1/2) predicts half the energy that is left. The
    collisions counted match the Enskog integral within three Poisson errors plus the 1 % deficit
    that the thesis-size run measures at r = 0.9 (0.9917 +- 0.0017)."""
    from experiments import haff

    entry = haff.run(tmp_path, quick=True)["0.90"]
    assert entry["number"] == 1000 and entry["collision_times"] > 7.9
    assert entry["max_energy_error"] < 0.03
    assert abs(entry["final_energy_ratio"] / entry["final_haff_ratio"] - 1.0) < 0.03
    assert entry["final_thesis_printed_ratio"] < 0.6 * entry["final_energy_ratio"]
    assert abs(entry["collision_ratio"] - 1.0) < 3.0 / np.sqrt(entry["collisions_total"]) + 0.01
    for name in ("haff.json", "haff.md", "haff.png", "haff_r0.90.h5"):
        assert (tmp_path / name).exists()


def test_instability_quick(tmp_path):
    """Table 4.4's pipeline (quick: N = 1000, nu = 0.152 and 0.300, 100 collisions per particle in
    Haff's scaled time). The thresholds from the thesis's formula match Table 4.4 where its digits
    are printed (nu = 0.152: r_cl = 0.48, r_sh = 0.89). A verdict is asserted for runs above a
    threshold (a wave that does not grow stays near 1, far below the verdict bounds 5 and 1) and
    for runs at least 0.15 below it, where the predicted growth of ln A per collision,
    (r_sh^2 - r^2)/3 >= 0.04, gives a factor of e^4 or more over the run; just below a threshold
    single runs scatter across the verdict bound (the module docstring). A grown shear wave drives
    density fluctuations beyond linear theory (S = 0.89 at nu = 0.152, r = 0.70, above r_cl), so the
    density verdict above r_cl is asserted where the shear wave did not grow. Shear waves grow where linear
    hydrodynamics predicts a growth above 0.05 per collision, and their fitted slope is positive."""
    from experiments import instability

    numbers = instability.run(tmp_path, quick=True)
    dilute = numbers["densities"]["0.152"]
    assert round(dilute["r_cl"], 2) == 0.48 and round(dilute["r_sh"], 2) == 0.89
    for nu, entry in numbers["densities"].items():
        for member in entry["members"]:
            r = member["restitution"]
            if abs(r - entry["r_sh"]) >= 0.15 or r > entry["r_sh"]:
                assert member["shear_grew"] == (r < entry["r_sh"]), (nu, r)
            if (r > entry["r_cl"] and not member["shear_grew"]) or entry["r_cl"] - r >= 0.15:
                assert member["density_grew"] == (r < entry["r_cl"]), (nu, r)
            if member["shear_growth_predicted"] > 0.05:
                assert member["shear_growth_per_collision"] > 3.0 * member["shear_growth_error"], (nu, r)
    for name in ("instability.h5", "instability.json", "instability.md", "instability.png"):
        assert (tmp_path / name).exists()


def test_repulsive_cooling_quick(tmp_path):
    """Figs 4.7-4.9's pipeline (quick: N = 216, nu = 0.076, three Haff times). The barrier thins
    the collisions: the member at x(0) = 1.46 collides far less than the neutral one (by more than
    ten Poisson errors). Where the barrier matters (x(0) >= 0.1) the thesis's eq 4.25/4.26
    predicts the final energy better than Haff's law and better than the two-particle exp(-x),
    and the fitted alpha of eq 4.25 agrees with the thesis's formula over the same windows
    within three of its standard errors."""
    numbers = repulsive_cooling.run(tmp_path, quick=True)
    neutral, *charged = numbers["members"]
    assert neutral["x0"] == 0.0
    assert neutral["collisions"] - charged[-1]["collisions"] > 10.0 * np.sqrt(neutral["collisions"] + charged[-1]["collisions"])
    for member in charged:
        if member["x0"] >= 0.1:
            over = {k: abs(np.log(v)) for k, v in member["final_energy_over_prediction"].items()}
            assert over["thesis eq 4.25/4.26"] < min(over["Haff"], over["two-particle exp(-x)"]), member["x0"]
    assert abs(numbers["alpha"] - numbers["alpha_thesis_eq_4_25_same_windows"]) < 3.0 * numbers["alpha_error"]
    for name in ("repulsive_cooling.h5", "repulsive_cooling.json", "repulsive_cooling.md", "repulsive_cooling.png"):
        assert (tmp_path / name).exists()


def test_arrhenius_quick_at_the_densest_gas(tmp_path):
    """Fig 4.11's pipeline (quick: N = 216, three Haff times, here nu = 0.152 alone). The barrier
    suppresses the dissipation: the Arrhenius slope is positive by more than ten standard errors,
    and it agrees with the slope that the thesis's own barrier (eq 4.25 with eq 4.26) gives over the
    same windows within four of them (the errors count the Poisson noise per window only; the hot
    start adds a bias the page states). The neutral member dissipates at Haff's rate within 5 %
    (three Poisson errors of its ~3000 collisions, plus the soft contacts' 1-2 % deficit)."""
    from experiments import arrhenius

    entry = arrhenius.run(tmp_path, quick=True, densities=(0.152,))["0.152"]
    assert entry["number"] == 216 and entry["every"] == 50
    assert entry["alpha"] > 10.0 * entry["alpha_error"]
    assert abs(entry["alpha"] - entry["thesis_barrier_alpha"]) < 4.0 * entry["alpha_error"]
    assert abs(entry["haff_offset"] - 1.0) < 0.05
    for name in ("arrhenius.h5", "arrhenius.json", "arrhenius.md", "arrhenius.png"):
        assert (tmp_path / name).exists()


def test_method_cooling_quick_at_the_densest_gas(tmp_path):
    """Figs 3.11-3.12's pipeline (quick: N = 216, nu = 0.152, every method kicked every 25 steps,
    0.2 Haff times). In this hot regime (m T_g/|E| >= 4.8) no method parts from the N^2 run or
    from the true periodic sum (P3M) by more than three standard errors of the temperature of N
    particles, 3 sqrt(2/(3N)). With H = 1 and the 27-cell near field a periodic HLC has no far
    field, so its monopole and quadrupole runs are the same sum to the last digit."""
    from experiments import method_cooling

    numbers = method_cooling.run(tmp_path, quick=True, densities=(0.152,))
    assert {r["method"] for r in numbers["runs"]} == {"N^2 shifted", "HLC m H=1", "HLC m+q H=1", "P3M 1e-3"}
    for row in numbers["comparison"] + numbers["comparison_to_periodic"]:
        assert row["parts_at_time"] is None, row
        assert abs(row["final_ratio"] - 1.0) < 3.0 * np.sqrt(2.0 / (3.0 * numbers["number"])), row
    finals = {(r["c"], r["method"]): r["final_ratio"] for r in numbers["comparison"]}
    for c in method_cooling.THESIS_STRENGTHS:
        assert finals[(c, "HLC m H=1")] == finals[(c, "HLC m+q H=1")]
    for name in ("method_cooling.h5", "method_cooling.json", "method_cooling.md", "method_cooling.png"):
        assert (tmp_path / name).exists()


def test_transition_is_the_first_rise_beyond_the_temperature_noise():
    """Fig 3.12's transition time: a homogeneous cooling gas whose T_g wanders by less than three
    standard errors of the temperature of N particles (3 sqrt(2/(3N)) = 0.035 at N = 4913) has
    none; a rise beyond that dates it at the lowest T_g before the rise, and a clustered gas that
    cools below that minimum later keeps its first date."""
    from experiments.method_cooling import transition

    number, time_axis = 4913, np.linspace(0.0, 5.0, 501)
    haff = 1.0 / (1.0 + time_axis) ** 2
    # within the noise: a wobble whose rise from trough to crest is 3 %
    noise = 1.0 + 0.015 * np.sin(40.0 * time_axis) * (time_axis > 3.0)
    assert transition(time_axis, haff * noise, number) is None
    infall = haff * (1.0 + 8.0 * np.clip(time_axis - 2.0, 0.0, None))  # the kinetic energy rises from t = 2
    cooled_on = infall * np.where(time_axis > 4.0, 1e-2, 1.0)  # later far below the first minimum
    for curve in (infall, cooled_on):
        assert transition(time_axis, curve, number) == 2.0


def test_barrier_sweep_quick_at_the_thesis_density(tmp_path):
    """Figs 4.12-4.13's pipeline (quick: N = 216, nu = 0.076 alone, x to 4.5, two replicas). The
    fitted beta and gamma of eq 4.24 and delta of eq 4.25 agree with Table 4.2 (the thesis's
    N = 1000 sweeps) within three of their fit errors (measured 1.7 sigma at most). With a single
    density eq 4.26, which ties the densities together, is reported as undetermined, not fitted."""
    from experiments import barrier_sweep

    numbers = barrier_sweep.run(tmp_path, quick=True, densities=(0.076,))
    entry, thesis = numbers["densities"]["0.076"], theory.THESIS_TABLE_4_2[0.076]
    assert len(entry["x"]) == 9 and all(entry["fitted"])
    for name in ("beta", "gamma", "delta"):
        assert abs(entry[name]["value"] - thesis[name]) < 3.0 * entry[name]["error"], name
    assert set(numbers["eq_4_26"]["undetermined"]) == set(numbers["eq_4_26"]["parameters"])
    for name in ("barrier_sweep.h5", "barrier_sweep.json", "barrier_sweep.md", "barrier_sweep.png", "nu_0.076.h5"):
        assert (tmp_path / name).exists()


def test_attractive_cooling_quick_at_the_densest_gas(tmp_path):
    """Figs 4.16-4.23's pipeline (quick: N = 216, nu = 0.152, c_e four times the thesis's -2e7 at
    r = 0.85 and 0.95). Both members leave the homogeneous state before the bare Jeans threshold of
    the box (the excluded volume's S(2 pi/L) < 1 stabilises the dense gas), and the two
    independent signs of it agree: the collision rate's rise beyond eq 4.27's 2 - exp(-x) and the
    first inhomogeneous configuration (count dispersion and largest cluster) lie within 10 % of
    each other in time. The more dissipative member cools faster, clusters first and agglomerates
    well before the end (measured at 1.3 s of 3.0 s)."""
    from experiments import attractive_cooling

    numbers = attractive_cooling.run(tmp_path, quick=True, densities=(0.152,))["0.152"]
    dissipative, elastic = numbers["members"]
    for member in (dissipative, elastic):
        assert 0.0 < member["onset_thermal_energy"] < numbers["jeans_thermal_energy"]
        assert abs(member["first_inhomogeneous_snapshot"] / member["onset_time"] - 1.0) < 0.1
    assert dissipative["final_regime"] == "agglomerate"
    assert dissipative["onset_time"] < elastic["onset_time"]
    assert (tmp_path / "nu_0.152" / "attractive_cooling.h5").exists()
