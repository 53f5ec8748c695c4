"""The long-range method and outer step granjax chooses (method = "auto", every = 0)."""

import math

import numpy as np
import pytest

import granjax
from granjax.io.h5md import read_scene
from granjax.runner import run_scene, summary
from granjax.scenes import choice

THESIS_C = 2e8  # the ch. 4 repulsion


def small_gas(**long_range):
    """The demo gas at N = 216, elastic, with the thesis's repulsion and the given long-range keys."""
    return granjax.demo_scene().replace(
        particles={"number": 216}, contact={"restitution": 1.0},
        integration={"duration": 0.1, "equilibration": 0.0, "record_every": 250, "records_per_block": 20},
        long_range={"thesis_c": THESIS_C, **long_range})


def outer_step_by_the_rule(scene, tolerance):
    """K of the module doc's rule, recomputed here: the largest divisor of record_every with
    K dt <= sqrt(tolerance) 2a / sqrt(6 T_g) (a repulsive gas: no infall speed)."""
    p = scene.particles
    limit = math.sqrt(tolerance) * 2.0 * p.radius / math.sqrt(6.0 * p.temperature)
    every = scene.integration.record_every
    return max(k for k in range(1, every + 1) if every % k == 0 and k * scene.time_step <= limit)


def energy_error(scene):
    records = granjax.run(scene)
    energy = records["kinetic_energy"][0] + records["elastic_energy"][0] + records["potential_energy"][0]
    return float(np.max(np.abs(energy / energy[0] - 1.0)))


def test_a_periodic_gas_gets_p3m_at_its_tolerance_and_the_rules_outer_step():
    scene = small_gas(method="auto", every=0, tolerance=1e-3)
    positions = np.random.default_rng(0).uniform(0.0, scene.box[0], (216, 3))
    chosen = choice.resolved(scene, positions, np.full(216, scene.particles.mass)).long_range
    assert chosen.method == "p3m" and chosen.settings.tolerance == 1e-3
    assert chosen.every == outer_step_by_the_rule(scene, 1e-3) == 50
    assert "every = 50" in chosen.chosen and "p3m" in chosen.chosen
    # a looser tolerance allows a longer outer step, never a shorter one
    loose = choice.resolved(scene.replace(long_range={"tolerance": 1e-2}), positions, np.full(216, 1.0)).long_range
    assert loose.every == outer_step_by_the_rule(scene, 1e-2) >= chosen.every


def test_a_small_walled_gas_gets_the_exact_direct_sum():
    """N = 216 in walls: the direct sum (216^2 pairs, ~0.05 ms) is cheaper than any P3M mesh."""
    scene = small_gas(method="auto").replace(boundary={"kind": "walls"})
    positions = np.random.default_rng(0).uniform(0.1, 0.9, (216, 3)) * scene.box[0]
    chosen = choice.resolved(scene, positions, np.full(216, scene.particles.mass)).long_range
    assert chosen.method == "direct" and chosen.every == 1  # every was given: kept


def test_a_scene_that_chose_itself_is_left_alone():
    scene = small_gas(method="p3m", every=5)
    assert not choice.needs_choice(scene)
    assert choice.resolved(scene, np.zeros((216, 3)), np.ones(216)) is scene


def test_the_chosen_outer_step_sits_at_the_knee_of_the_energy_error():
    """Elastic runs of 0.1 s (5000 steps): at the chosen K = 50 the largest relative energy
    deviation stays within 4x velocity Verlet's own (K = 1; measured 1.6e-5 against 6.8e-6),
    while 2.5x that outer step (K = 125) is at least 4x worse (measured 2.0e-4): r-RESPA's
    error grows like K^2 once it leaves Verlet's level, so the rule neither wastes kicks nor
    overshoots."""
    verlet = energy_error(small_gas(method="auto", every=1))
    chosen = energy_error(small_gas(method="auto", every=0))
    longer = energy_error(small_gas(method="auto", every=125))
    assert chosen <= 4.0 * verlet
    assert longer >= 4.0 * chosen


def test_a_run_says_what_it_chose_and_a_resumed_run_keeps_it(tmp_path):
    scene = small_gas(method="auto", every=0).replace(integration={"duration": 0.02, "records_per_block": 1})
    output = str(tmp_path / "auto.h5")
    result = run_scene(scene, output)
    stored = read_scene(output).long_range
    assert stored.method == "p3m" and stored.every == 50 and stored.chosen.startswith("p3m at tolerance 0.001")
    assert result.final.scene.long_range == stored
    assert "chosen by granjax: p3m" in summary(result.final.scene, result.records)
    resumed = run_scene(scene.replace(integration={"duration": 0.04}), output, resume=True)
    assert resumed.final.scene.long_range == stored
    assert resumed.records.time[-1] == pytest.approx(0.04)


def test_auto_settings_are_validated():
    with pytest.raises(ValueError, match="long_range.tolerance"):
        small_gas(method="auto", tolerance=2.0)
    with pytest.raises(ValueError, match="long_range.every"):
        small_gas(method="auto", every=-1)
