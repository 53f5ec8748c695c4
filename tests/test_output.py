"""H5MD layout, bit-identical resume, a killed run leaves a readable file, the CLI."""

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import granjax
from granjax.cli import main as cli_main
from granjax.runner import read_records
from tests.reference import SMALL_SCENE_TOML as SCENE_TOML

SMALL = granjax.demo_scene().replace(
    particles={"number": 200},
    integration={"duration": 0.06, "equilibration": 0.01, "record_every": 50, "records_per_block": 10},
    output={"snapshot_every": 10},
)


def test_h5md_layout(tmp_path):
    path = tmp_path / "run.h5"
    records = granjax.run(SMALL, str(path))
    with h5py.File(path, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "granjax"
        assert f["h5md/creator"].attrs["version"] == granjax.__version__
        # the host that wrote it: CPU, SIMD, cores and versions (one record, as the run did not resume)
        assert json.loads(f["h5md/creator"].attrs["machines"]) == [granjax.runtime.host.machine()]
        for name in ("kinetic_energy", "temperature", "collisions"):
            group = f[f"observables/{name}"]
            assert group["step"].shape == group["time"].shape == group["value"].shape[:1] == (61,)
        position = f["particles/all/position"]
        assert position["value"].shape[1:] == (200, 3) and position["value"].attrs["unit"] == "m"
        frames = position["value"].shape[0]
        np.testing.assert_allclose(f["particles/all/box/edges/value"][:], [[SMALL.particles.box_side] * 3] * frames)
        assert list(f["particles/all/box"].attrs["boundary"]) == ["periodic"] * 3
        assert f["parameters/contact"].attrs["restitution"] == 0.9
        np.testing.assert_array_equal(f["observables/collisions/value"][:], records["collisions"][0])
    # the last snapshot is the final state
    with h5py.File(path, "r") as f:
        assert f["particles/all/position/step"][-1] == records.step[-1]


# near_field="cells": the resume logic is what is tested, and this variant steps 5x faster at N = 200
WITH_HLC = SMALL.replace(long_range={"method": "hlc", "thesis_c": 2e8, "levels": 1, "near_field": "cells"},
                         integration={"duration": 0.015, "record_every": 25})


# the periodic P3M keeps its short-range pair list between steps: the checkpoint must carry it
WITH_P3M = SMALL.replace(long_range={"method": "p3m", "thesis_c": 2e8, "tolerance": 1e-2},
                         integration={"duration": 0.015, "record_every": 25})


@pytest.mark.parametrize("scene", [SMALL, WITH_HLC, WITH_P3M], ids=["contacts", "contacts+hlc", "contacts+p3m"])
def test_resume_is_bit_identical(tmp_path, scene, monkeypatch):
    whole = tmp_path / "whole.h5"
    split = tmp_path / "split.h5"
    reference = granjax.run(scene, str(whole))
    granjax.run(scene.replace(integration={"duration": scene.integration.duration / 3}), str(split))
    bars = []

    class Bar:  # records what the run tells its progress bar
        def __init__(self, total, initial=0, **_):
            self.total, self.n = total, initial
            bars.append(self)

        def __enter__(self):
            return self

        def __exit__(self, *_):
            return False

        def update(self, steps):
            self.n += steps

        def set_postfix(self, **_):
            pass

    monkeypatch.setattr("granjax.runner.tqdm", Bar)
    done = len(granjax.io.read_records(split, scene.particles.number).step) - 1
    resumed = granjax.run(scene, str(split), resume=True, progress=True)
    # the bar starts where the file ended and ends at its total, the steps of every record
    every = scene.integration.record_every
    assert bars[0].total == (len(reference.step) - 1) * every == bars[0].n
    assert bars[0].total - done * every == resumed.step[-1] - resumed.step[done]
    for name in ("kinetic_energy", "temperature", "collisions", "momentum", "potential_energy"):
        np.testing.assert_array_equal(resumed[name], reference[name])
    with h5py.File(whole, "r") as a, h5py.File(split, "r") as b:
        # resumed on the host that began it: still one machine record
        assert b["h5md/creator"].attrs["machines"] == a["h5md/creator"].attrs["machines"]
        np.testing.assert_array_equal(a["particles/all/position/value"][-1], b["particles/all/position/value"][-1])
        np.testing.assert_array_equal(a["particles/all/position/step"][:], b["particles/all/position/step"][:])


def test_checkpoint_of_an_earlier_granjax_resumes_where_its_scene_is_the_same():
    """A checkpoint records its scene as JSON; one written before a scene key existed lacks it.
    It is the same run where the key takes its default (long_range.chosen came after checkpoints
    of month-long runs), and a different one where any recorded value differs."""
    from granjax.runner import identity, same_identity

    scene = SMALL.replace(long_range={"method": "direct", "thesis_c": 2e7, "every": 25})
    earlier = json.loads(identity(scene))
    del earlier["long_range"]["chosen"]
    assert same_identity(json.dumps(earlier), scene)
    assert same_identity(identity(scene), scene.replace(integration={"duration": 1.0}))  # a resume may extend
    assert not same_identity(json.dumps(earlier), scene.replace(contact={"restitution": 0.8}))
    assert not same_identity(json.dumps({"particles": {"number": -1}}), scene)


def test_killed_run_leaves_a_readable_file_and_resumes(tmp_path):
    scene = tmp_path / "long.toml"
    scene.write_text(SCENE_TOML.replace("duration = 0.06", "duration = 20.0"))
    output = tmp_path / "long.h5"
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    process = subprocess.Popen([sys.executable, "-m", "granjax.cli", "run", str(scene), "-o", str(output), "--no-progress"], env=env)
    deadline = time.time() + 240
    while time.time() < deadline:
        time.sleep(1.0)
        if os.path.exists(f"{output}.ckpt"):
            try:
                with h5py.File(output, "r") as f:
                    if f["observables/kinetic_energy/step"].shape[0] > 21:
                        break
            except OSError:
                pass
    process.send_signal(signal.SIGKILL)
    process.wait()
    records = read_records(str(output), 200)  # readable after SIGKILL
    assert len(records.time) > 21
    assert np.all(np.isfinite(records["kinetic_energy"]))
    # resume from the checkpoint and finish 10 records later: a gap-free, uniformly stepped series
    done = int(np.load(f"{output}.ckpt")["meta/records_done"])
    scene.write_text(SCENE_TOML.replace("duration = 0.06", f"duration = {(done + 10) * 50 * 2e-5!r}"))
    assert cli_main(["run", str(scene), "-o", str(output), "--resume", "--no-progress"]) == 0
    resumed = read_records(str(output), 200)
    assert len(resumed.time) == done + 11
    np.testing.assert_array_equal(np.diff(resumed.step), 50)


def test_cli_runs_a_scene_and_rejects_bad_keys(tmp_path):
    scene = tmp_path / "small.toml"
    scene.write_text(SCENE_TOML)
    done = subprocess.run([sys.executable, "-m", "granjax.cli", "run", str(scene), "--no-progress"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "E_kin(t)/E_kin(0)" in done.stdout
    assert (tmp_path / "small.h5").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text("[contact]\nrestitutio = 0.9\n")
    failed = subprocess.run([sys.executable, "-m", "granjax.cli", "run", str(bad)], capture_output=True, text=True, timeout=600)
    assert failed.returncode == 2
    assert "unknown key contact.restitutio" in failed.stderr
