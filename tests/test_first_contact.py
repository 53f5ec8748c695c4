"""A user's first contact: quick start-up, malformed and oversized input refused cleanly, memory
estimates checked against XLA's own analysis, runs exported to files that real readers open."""

import json
import os
import subprocess
import sys
import textwrap

import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import granjax
from granjax.cli import main as cli_main
from granjax.runtime.memory import MemoryLimitError

# Every case must be refused (exit code 2) with a message that names what is wrong.
MALFORMED = {
    "syntax": ("[particles\nnumber = 10\n", "not valid TOML"),
    "unknown_key": ("[particles]\nnumbr = 10\n", "particles.numbr"),
    "unknown_section": ("[particle]\nnumber = 10\n", "'particle'"),
    "wrong_type": ('[particles]\nnumber = "ten"\n', "particles.number"),
    "nan": ("[contact]\nrestitution = nan\n", "contact.restitution"),
    "inf": ("[particles]\nradius = inf\n", "particles.radius"),
    "negative": ("[contact]\ncontact_time = -1.0\n", "contact.contact_time"),
    "out_of_range": ("[particles]\nvolume_fraction = 0.9\n", "particles.volume_fraction"),
    "bad_choice": ('[boundary]\nkind = "torus"\n', "boundary.kind"),
    "conflict": ('[long_range]\nmethod = "pme"\n[boundary]\nkind = "walls"\n', "pme"),
    "not_multiple": ("[long_range]\nevery = 3\n[integration]\nrecord_every = 100\n", "long_range.every"),
    "too_many_particles": ("[particles]\nnumber = 10000000000\n", "particles.number"),
    "too_many_members": ("[ensemble]\nmembers = 100000000\n", "ensemble.members"),
    "binary": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "not UTF-8"),
}


def _write(path, content):
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


def test_malformed_scenes_are_refused_fast_without_importing_jax(tmp_path):
    """All cases in one fresh interpreter: each refusal names the key (or the file) and takes
    < 2 s, and validation never imports JAX or jax-md (the 2 s budget of issue 18 holds on an idle
    2-core machine; the bound here is 5 s because CI shares the cores with a second worker)."""
    cases = {name: str(_write(tmp_path / f"{name}.toml", content)) for name, (content, _) in MALFORMED.items()}
    cases["missing_file"] = str(tmp_path / "nowhere.toml")
    cases["directory"] = str(tmp_path)
    missing_output = str(tmp_path / "no" / "such" / "folder" / "out.h5")
    good = str(_write(tmp_path / "good.toml", "[particles]\nnumber = 10\n"))
    script = textwrap.dedent(f"""
        import contextlib, io, json, sys, time
        from granjax.cli import main
        cases = json.loads({json.dumps(json.dumps(cases))})
        cases = {{k: ["run", v, "-o", {json.dumps(str(tmp_path / "out.h5"))}] for k, v in cases.items()}}
        cases["missing_output_folder"] = ["run", {json.dumps(good)}, "-o", {json.dumps(missing_output)}]
        out = {{}}
        for name, argv in cases.items():
            err = io.StringIO()
            start = time.perf_counter()
            with contextlib.redirect_stderr(err):
                code = main(argv)
            out[name] = dict(code=code, seconds=time.perf_counter() - start, message=err.getvalue())
        out["heavy"] = [m for m in ("jax", "jaxlib", "jax_md", "h5py", "scipy") if m in sys.modules]
        print(json.dumps(out))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result.pop("heavy") == []
    expected = {name: match for name, (_, match) in MALFORMED.items()}
    expected |= {"missing_file": "nowhere.toml", "directory": "is a directory", "missing_output_folder": "does not exist"}
    for name, match in expected.items():
        case = result[name]
        assert case["code"] == 2, (name, case)
        assert match in case["message"], (name, case["message"])
        assert "Traceback" not in case["message"]
        assert case["seconds"] < 5.0, (name, case["seconds"])
    assert "line 1" in result["syntax"]["message"] and "line 1" in result["binary"]["message"]
    assert not os.path.exists(tmp_path / "out.h5")


def test_cli_help_is_quick_and_imports_nothing_heavy():
    """``granjax --help`` in a fresh interpreter: well under the ~7 s that importing jax-md cost."""
    script = ("import sys, time; t = time.perf_counter()\nfrom granjax.cli import main\ntry:\n main(['--help'])\n"
              "except SystemExit:\n pass\nprint(time.perf_counter() - t, 'jax' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    seconds, jax_loaded = done.stdout.strip().splitlines()[-1].split()
    assert "granjax export" in done.stdout and jax_loaded == "False"
    assert float(seconds) < 5.0


def test_refusal_leaves_an_existing_output_untouched(tmp_path):
    output = tmp_path / "precious.h5"
    output.write_bytes(b"an earlier run")
    for content, _ in MALFORMED.values():
        assert cli_main(["run", str(_write(tmp_path / "bad.toml", content)), "-o", str(output)]) == 2
    assert output.read_bytes() == b"an earlier run"


def test_jax_md_heavy_submodules_stay_unloaded_until_used():
    """granjax's own jax-md imports leave rigid_body and nn unexecuted; a user still gets them."""
    script = ("import sys, granjax\ngranjax.run\nimport jax_md\n"
              "lazy = [m for m in ('rigid_body', 'nn', 'energy') if type(sys.modules['jax_md.' + m]).__name__ == '_LazyModule']\n"
              "print(lazy, 'e3nn_jax' in sys.modules, jax_md.energy.soft_sphere.__name__, 'e3nn_jax' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.stdout.strip().splitlines()[-1] == "['rigid_body', 'nn', 'energy'] False soft_sphere True", done.stderr


# memory ------------------------------------------------------------------------------------------

def _xla_bytes(function, *shapes):
    analysis = jax.jit(function).lower(*shapes).compile().memory_analysis()
    return analysis.temp_size_in_bytes + analysis.argument_size_in_bytes + analysis.output_size_in_bytes


def test_oversized_requests_are_refused_before_allocation():
    with pytest.raises(MemoryLimitError, match=r"particles.number = 10000000000.*TB"):
        granjax.demo_scene().replace(particles={"number": 10**10})
    from granjax.forces.hlc import HLC

    # issue 18's case: a 3-D HLC, H = 4, full cover over a thin box asked XLA for 44 GB
    with pytest.raises(MemoryLimitError, match=r"HLC levels = 4.*GB.*fewer levels"):
        HLC((0.25, 0.25, 0.01), 4, False, capacity=4)
    with pytest.raises(MemoryLimitError, match=r"order = 'exact'.*'m\+q' instead of 'exact'"):
        HLC((0.02,) * 3, 3, True, capacity=200, order="exact")
    from granjax.forces.p3m import P3M

    with pytest.raises(MemoryLimitError, match=r"P3M mesh spacing = 1e-05 m.*coarser mesh"):
        P3M((0.02,) * 3, 1e-5, 2e-5, 8e-5, capacity=4)
    from granjax.rings.scene import RingScene

    with pytest.raises(MemoryLimitError, match="ring.number"):
        RingScene(number=10**10, box_side=1e3)


def test_memory_limit_is_the_one_given(monkeypatch):
    monkeypatch.setenv("GRANJAX_MEMORY_LIMIT", "1M")
    with pytest.raises(MemoryLimitError, match=r"particles.number = 1000 x ensemble.members = 1 needs about 1.8\d MB.*1.05 MB"):
        granjax.demo_scene()


@pytest.mark.parametrize("levels, periodic, order, flat, capacity, number", [
    (2, True, "m+q", False, 8, 1000), (2, False, "m", False, 6, 1000), (2, True, "exact", False, 6, 500),
    (3, False, "m+q", True, 6, 2000)])
def test_hlc_memory_estimate_matches_xla(levels, periodic, order, flat, capacity, number):
    """The estimate is at least 1/1.5 and at most 2x XLA's memory analysis of the compiled evaluation.

    XLA's figure depends on its fusion configuration: the periodic m+q case asked for 15.9 MB with
    XLA's YNN library fusions and 9.2 MB without them (granjax turns them off) before the
    evaluation was restructured into fused per-tile reductions; it now asks for 4.7 MB, the
    estimate being 5.5 MB (the other cases: 19.4 / 22.3, 53.9 / 67.2 and 6.8 / 7.9 MB)."""
    from granjax.forces.hlc import HLC

    box = (0.06, 0.06, 0.003) if flat else (0.02,) * 3
    structure = HLC(box, levels, periodic, capacity=capacity, order=order, flat=flat)
    measured = _xla_bytes(structure.__call__, jax.ShapeDtypeStruct((number, 3), jnp.float64),
                          jax.ShapeDtypeStruct((number,), jnp.float64), 1.0)
    assert 1 / 1.5 < structure.memory_estimate() / measured < 2.0


def test_p3m_and_run_memory_estimates_bound_xla():
    """P3M and a whole step block: never below XLA's analysis, at most 2.5x above it."""
    from granjax import runner
    from granjax.dynamics.simulation import _block_fn
    from granjax.forces.p3m import P3M
    from granjax.runtime.memory import contact_pairs_per_particle, run_bytes

    structure = P3M((0.05,) * 3, 1e-3, 1.2e-3, 4.8e-3, capacity=10)
    measured = _xla_bytes(structure.__call__, jax.ShapeDtypeStruct((5000, 3), jnp.float64),
                          jax.ShapeDtypeStruct((5000,), jnp.float64), 1.0)
    assert 1.0 < structure.memory_estimate() / measured < 2.5
    scene = granjax.demo_scene().replace(particles={"number": 8000}, integration={"record_every": 10})
    states = runner.initial_states(scene)
    integrator = runner.build(scene, states.position)
    neighbors = integrator.search.allocate_ensemble(states.position, states.radius)
    params = runner.parameters(scene)
    measured = _xla_bytes(_block_fn(integrator, 10, 5), states, neighbors, params)
    estimate = run_bytes(8000, 1, contact_pairs_per_particle(0.076, 1.5))
    assert 1.0 < estimate / measured < 2.5


# export and viewing ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """Two members of 60 grains between walls, seven snapshots (t = 0 and every 5 of 30 records)."""
    path = tmp_path_factory.mktemp("export") / "run.h5"
    scene = granjax.demo_scene().replace(
        particles={"number": 60}, boundary={"kind": "walls"}, ensemble={"members": 2},
        integration={"duration": 0.03, "equilibration": 0.0, "record_every": 50, "records_per_block": 5},
        output={"snapshot_every": 5})
    granjax.run(scene, str(path))
    with h5py.File(path, "r") as f:
        position = np.stack([f[f"particles/member_00{k}/position/value"][()] for k in range(2)], axis=1)
        velocity = np.stack([f[f"particles/member_00{k}/velocity/value"][()] for k in range(2)], axis=1)
        times = f["particles/member_000/position/time"][()]
        box = f["particles/member_000/box/edges/value"][0]
    assert position.shape == (7, 2, 60, 3)
    return path, position, velocity, times, box


def test_xyz_export_reads_back_in_ase_and_mdanalysis(small_run, tmp_path):
    import ase.io as ase_io
    import MDAnalysis as mda

    path, position, velocity, times, box = small_run
    out = tmp_path / "run.xyz"
    assert cli_main(["export", str(path), "--format", "xyz", "-o", str(out)]) == 0
    frames = ase_io.read(out, index=":")
    assert len(frames) == 7
    for k, atoms in enumerate(frames):
        np.testing.assert_allclose(atoms.positions, position[k].reshape(-1, 3), rtol=1e-15, atol=0)
        np.testing.assert_allclose(atoms.arrays["velo"], velocity[k].reshape(-1, 3), rtol=1e-15, atol=0)
        np.testing.assert_array_equal(atoms.arrays["member"], np.repeat([0, 1], 60))
        np.testing.assert_allclose(atoms.arrays["radius"], 5e-4)
        np.testing.assert_allclose(np.diag(atoms.cell.array), box)
        assert atoms.info["Time"] == pytest.approx(times[k], rel=1e-15)
    universe = mda.Universe(str(out), format="XYZ")
    assert len(universe.trajectory) == 7
    universe.trajectory[-1]
    np.testing.assert_allclose(universe.atoms.positions, position[-1].reshape(-1, 3), rtol=2e-7)  # float32


def test_member_and_frame_selection(small_run, tmp_path):
    import ase.io as ase_io

    path, position, *_ = small_run
    out = tmp_path / "one.xyz"
    assert cli_main(["export", str(path), "--format", "xyz", "-o", str(out), "--member", "1", "--frames", "-1"]) == 0
    (atoms,) = ase_io.read(out, index=":")
    np.testing.assert_allclose(atoms.positions, position[-1, 1], rtol=1e-15, atol=0)
    assert cli_main(["export", str(path), "--format", "xyz", "-o", str(out), "--member", "2"]) == 2
    assert cli_main(["export", str(path), "--format", "xyz", "-o", str(out), "--frames", "7"]) == 2


def test_vtu_export_reads_back_in_meshio(small_run, tmp_path):
    import meshio

    from granjax.io.export import export

    path, position, velocity, times, _ = small_run
    written = export(str(path), str(tmp_path / "run.vtu"), "vtu", frames=slice(1, 4))
    assert [os.path.basename(w) for w in written] == ["run_0000.vtu", "run_0001.vtu", "run_0002.vtu", "run.pvd"]
    for k, name in enumerate(written[:3]):
        mesh = meshio.read(name)
        np.testing.assert_allclose(mesh.points, position[k + 1].reshape(-1, 3), rtol=1e-15, atol=0)
        np.testing.assert_allclose(mesh.point_data["velocity"], velocity[k + 1].reshape(-1, 3), rtol=1e-15, atol=0)
        np.testing.assert_array_equal(mesh.point_data["member"], np.repeat([0, 1], 60))
    collection = open(written[-1]).read()
    assert f'timestep="{times[1]:.17g}" file="run_0000.vtu"' in collection


def test_lammps_dump_reads_back_in_mdanalysis(small_run, tmp_path):
    import MDAnalysis as mda

    path, position, velocity, _, box = small_run
    out = tmp_path / "run.lammpstrj"
    assert cli_main(["export", str(path), "--format", "lammps-dump", "-o", str(out)]) == 0
    universe = mda.Universe(str(out), format="LAMMPSDUMP")
    assert len(universe.trajectory) == 7
    for k, _ in enumerate(universe.trajectory):
        np.testing.assert_allclose(universe.atoms.positions, position[k].reshape(-1, 3), rtol=2e-7)
        np.testing.assert_allclose(universe.dimensions[:3], box, rtol=2e-7)
    assert "ITEM: BOX BOUNDS ff ff ff" in out.read_text()  # walls


def test_h5md_file_opens_in_mdanalysis_in_its_units(small_run):
    from granjax.io.mdanalysis import universe

    path, position, velocity, times, box = small_run
    u = universe(path)
    assert len(u.trajectory) == 7
    for k, ts in enumerate(u.trajectory):
        np.testing.assert_allclose(u.atoms.positions * 1e-10, position[k, 0], rtol=2e-7)  # Angstrom
        np.testing.assert_allclose(u.atoms.velocities * 100.0, velocity[k, 0], rtol=2e-6)  # Angstrom/ps -> m/s
        assert ts.time == pytest.approx(times[k] * 1e12, rel=1e-12)  # ps
    with h5py.File(path, "r") as f:
        assert f["particles/member_000/position/value"].attrs["unit"] == "m"
        assert f["particles/member_000/velocity/value"].attrs["unit"] == "m s-1"
        assert f["observables/temperature/value"].attrs["unit"] == "m2 s-2"
        assert f["observables/momentum/value"].attrs["unit"] == "kg m s-1"


def test_plot_draws_a_png(small_run, tmp_path):
    path, *_ = small_run
    out = tmp_path / "run.png"
    assert cli_main(["plot", str(path), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
