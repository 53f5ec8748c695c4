"""Bad input fails early with a message that names the parameter, the value and the range."""

import jax.numpy as jnp
import pytest

import granjax
from granjax.scenes.scene import Scene


@pytest.mark.parametrize(
    "section, key, value, match",
    [
        ("particles", "volume_fraction", 0.64, r"particles.volume_fraction = 0.64 is out of range; allowed: \(0, 0.64\)"),
        ("particles", "volume_fraction", 0.7, r"particles.volume_fraction"),
        ("contact", "restitution", 0.0, r"contact.restitution = 0\.0 .*\(0, 1\]"),
        ("contact", "restitution", 1.2, r"contact.restitution = 1\.2"),
        ("particles", "radius", -1e-4, r"particles.radius = -0\.0001"),
        ("integration", "steps_per_contact", 20.0, r"integration.steps_per_contact = 20"),
        ("particles", "number", 1, r"particles.number"),
        ("boundary", "kind", "spherical", r"boundary.kind = 'spherical'.*periodic"),
    ],
)
def test_bad_scene_values(section, key, value, match):
    with pytest.raises(ValueError, match=match):
        Scene.from_dict({section: {key: value}})


@pytest.mark.parametrize("method, key, value, match", [
    ("p3m", "precision", "float16", r"long_range.precision = 'float16'.*float32"),
    ("hlc", "precision", "float16", r"long_range.precision = 'float16'.*float32"),
    ("p3m", "skin", -0.1, r"long_range.skin = -0\.1 is out of range; allowed: \[0, 1\]"),
    ("hlc", "order", "m+q+o", r"long_range.order = 'm\+q\+o' is not allowed; choose one of \['exact', 'm', 'm\+q'\]"),
    # a key of another method, or of none: named with the keys the method has
    ("pme", "precision", "float32", r"unknown key long_range.precision = 'float32'; allowed keys of method = 'pme' "
                                    r"in \[long_range\]: \['skin'\]"),
    ("p3m", "levels", 2, r"unknown key long_range.levels = 2; allowed keys of method = 'p3m'"),
    ("none", "tolerance", 1e-3, r"unknown key long_range.tolerance = 0.001; allowed keys of method = 'none'"),
    ("p3m", "tolerance", "tight", r"long_range.tolerance = 'tight' has the wrong type; expected float"),
])
def test_a_methods_own_keys_are_validated_by_the_method(method, key, value, match):
    with pytest.raises(ValueError, match=match):
        Scene.from_dict({"long_range": {"method": method, key: value}})


def test_a_change_of_method_drops_the_old_methods_keys_and_keeps_the_shared_ones():
    hlc = granjax.demo_scene().replace(long_range={"method": "hlc", "levels": 2, "thesis_c": 2e8, "every": 2})
    assert hlc.long_range.settings.levels == 2
    p3m = hlc.replace(long_range={"method": "p3m", "tolerance": 1e-2})
    assert (p3m.long_range.thesis_c, p3m.long_range.every, p3m.long_range.settings.tolerance) == (2e8, 2, 1e-2)
    assert "levels" not in p3m.to_dict()["long_range"]
    assert Scene.from_dict(p3m.to_dict(), name=p3m.name) == p3m


def test_unknown_keys_and_sections():
    with pytest.raises(ValueError, match=r"unknown key contact.restition = 0.9; allowed keys in \[contact\]"):
        Scene.from_dict({"contact": {"restition": 0.9}})
    with pytest.raises(ValueError, match=r"unknown scene section 'contacts'"):
        Scene.from_dict({"contacts": {}})
    with pytest.raises(ValueError, match=r"particles.number = 10.5 has the wrong type"):
        Scene.from_dict({"particles": {"number": 10.5}})


def test_unsafe_time_step_is_refused_with_a_safe_value():
    with pytest.raises(ValueError, match=r"time_step = 5e-05 s is unsafe.*z = t_c/dt = 20.*time_step <= 2e-05"):
        granjax.advise_time_step(1e-3, 5e-5)
    assert granjax.advise_time_step(1e-3) == pytest.approx(2e-5)


def test_non_finite_state_stops_the_run():
    from granjax import runner
    from granjax.dynamics.simulation import simulate

    scene = granjax.demo_scene().replace(particles={"number": 50}, integration={"equilibration": 0.0})
    states = runner.initial_states(scene)
    integrator = runner.build(scene, states.position)
    states = states.set(position=states.position.at[0, 3, 1].set(jnp.nan))
    neighbors = integrator.search.allocate_ensemble(jnp.nan_to_num(states.position), states.radius)
    params = runner.parameters(scene)
    with pytest.raises(FloatingPointError, match=r"non-finite position or velocity in ensemble member 0"):
        simulate(integrator, states, neighbors, params, records=1, record_every=10, records_per_block=1)


def test_non_finite_check_names_the_entry():
    from granjax._validation import require_finite

    with pytest.raises(ValueError, match=r"positions has a non-finite entry inf at index \(2, 0\)"):
        require_finite("positions", [[0, 0, 0], [1, 1, 1], [float("inf"), 0, 0]])


def test_state_rejects_non_finite_positions_and_negative_radius():
    from granjax.state import ParticleState

    with pytest.raises(ValueError, match=r"position has a non-finite entry nan at index \(1, 2\)"):
        ParticleState.create([[0.0, 0, 0], [1, 1, float("nan")]], [[0.0, 0, 0]] * 2, 1e-3, 1e-6)
    with pytest.raises(ValueError, match=r"radius = -0.001 is out of range; allowed: \(0, inf\]"):
        ParticleState.create([[0.0, 0, 0], [1, 1, 1]], [[0.0, 0, 0]] * 2, -1e-3, 1e-6)
