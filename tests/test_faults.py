"""Faults a long run meets on a real machine, each refused or survived without losing a file:
damaged checkpoints, unwritable folders, an output in use, an existing output, a full disk."""

import collections
import errno
import os
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from granjax.cli import main as cli_main
from granjax.io import checkpoint as checkpoint_module
from granjax.io import outputs
from granjax.io.h5md import H5MDWriter
from granjax.runner import read_records
from tests.reference import SMALL_SCENE_TOML as SCENE_TOML


def _scene(tmp_path, toml=SCENE_TOML):
    path = tmp_path / "scene.toml"
    path.write_text(toml)
    return str(path)


def _refused(capsys, argv, *needles):
    """Run the CLI in-process; it must exit 2 with one message holding every needle and no traceback."""
    code = cli_main(argv)
    message = capsys.readouterr().err
    assert code == 2, message
    assert "Traceback" not in message and message.startswith("granjax: error: ")
    for needle in needles:
        assert needle in message, (needle, message)
    return message


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """One finished CLI run: (folder, scene path, output path, the output's bytes)."""
    folder = tmp_path_factory.mktemp("finished")
    scene = _scene(folder)
    output = str(folder / "run.h5")
    assert cli_main(["run", scene, "-o", output, "--no-progress"]) == 0
    return folder, scene, output, open(output, "rb").read()


def test_existing_output_is_refused_then_replaced_only_when_asked(finished, capsys, tmp_path):
    _, scene, output, before = finished
    message = _refused(capsys, ["run", scene, "-o", output, "--no-progress"], output, "exists already", "--resume",
                       "--overwrite")
    assert open(output, "rb").read() == before
    print(message, file=sys.__stdout__)
    copy = tmp_path / "copy.h5"
    shutil.copy(output, copy)
    assert cli_main(["run", scene, "-o", str(copy), "--no-progress", "--overwrite"]) == 0
    # the replacement is a whole new run of the same scene: the same records, bit for bit
    a, b = read_records(output, 200), read_records(str(copy), 200)
    assert np.array_equal(a.values["kinetic_energy"], b.values["kinetic_energy"])


@pytest.mark.parametrize("damage", ["cut short", "one byte changed"])
def test_damaged_checkpoint_is_named_with_the_last_good_records(finished, capsys, tmp_path, damage):
    _, scene, output, _ = finished
    run = tmp_path / "run.h5"
    shutil.copy(output, run)
    good = open(f"{output}.ckpt", "rb").read()
    with open(f"{run}.ckpt", "wb") as handle:
        if damage == "cut short":
            handle.write(good[: len(good) // 2])
        else:
            data = bytearray(good)
            data[len(data) // 3] ^= 0x01  # inside an array's bytes, away from the zip directory
            handle.write(bytes(data))
    before = open(run, "rb").read()
    expected = "cut short" if damage == "cut short" else "CRC mismatch in "
    message = _refused(capsys, ["run", scene, "-o", str(run), "--resume", "--no-progress"], f"{run}.ckpt",
                       "is damaged", expected, "the last good records are in", "to step", "rerun without --resume")
    assert open(run, "rb").read() == before
    print(message, file=sys.__stdout__)


def test_checkpoint_behind_its_records_is_refused(finished, capsys, tmp_path):
    """A checkpoint from a later run than the records file (files mixed up by hand)."""
    _, scene, output, _ = finished
    run = tmp_path / "run.h5"
    shutil.copy(output, run)
    shutil.copy(f"{output}.ckpt", f"{run}.ckpt")
    with h5py.File(run, "a") as f:  # the records stop before the checkpoint's step
        for name in f["observables"]:
            for key in ("step", "time", "value"):
                f[f"observables/{name}/{key}"].resize(2, axis=0)
    _refused(capsys, ["run", scene, "-o", str(run), "--resume", "--no-progress"], "do not belong together")


def test_unwritable_folder_is_refused_before_anything_is_written(capsys, tmp_path, monkeypatch):
    """As root the permission bits do not stop a write, so the folder's refusal is injected at
    the probe file the check creates (the same OSError a read-only folder raises)."""
    def read_only(folder):
        raise PermissionError(errno.EACCES, "Permission denied", folder)

    monkeypatch.setattr(outputs, "_probe_folder", read_only)
    message = _refused(capsys, ["run", _scene(tmp_path), "-o", str(tmp_path / "out.h5"), "--no-progress"],
                       "cannot create files in folder", "Permission denied", "choose a folder you can write to")
    assert sorted(os.listdir(tmp_path)) == ["scene.toml"]
    print(message, file=sys.__stdout__)


def test_too_little_free_space_is_refused_before_anything_is_written(capsys, tmp_path, monkeypatch):
    usage = collections.namedtuple("usage", "total used free")
    monkeypatch.setattr(outputs.shutil, "disk_usage", lambda _: usage(2**30, 2**30 - 2**20, 2**20))
    message = _refused(capsys, ["run", _scene(tmp_path), "-o", str(tmp_path / "out.h5"), "--no-progress"],
                       "MiB free", "needs about", "free some space")
    assert sorted(os.listdir(tmp_path)) == ["scene.toml"]
    print(message, file=sys.__stdout__)


def test_output_in_use_refuses_the_newcomer_not_the_holder(capsys, tmp_path):
    """A run in another process holds its output; a second run on it with --overwrite (the one
    that could destroy it) is refused, and the first run finishes with a complete file."""
    scene = _scene(tmp_path, SCENE_TOML.replace("duration = 0.06", "duration = 2.0"))
    output = tmp_path / "busy.h5"
    first = subprocess.Popen([sys.executable, "-m", "granjax.cli", "run", scene, "-o", str(output), "--no-progress"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 240
        while not os.path.exists(f"{output}.ckpt") and first.poll() is None and time.time() < deadline:
            time.sleep(0.2)
        assert first.poll() is None, "the first run ended before the second could try"
        message = _refused(capsys, ["run", scene, "-o", str(output), "--no-progress", "--overwrite"],
                           "is in use by another granjax run", f"process {first.pid}", "choose another output")
        _refused(capsys, ["run", scene, "-o", str(output), "--no-progress", "--resume"], "in use")
        print(message, file=sys.__stdout__)
    finally:
        out, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    records = read_records(str(output), 200)
    assert records.time[-1] >= 2.0 - 1e-9 and not os.path.exists(f"{output}.lock")


@pytest.mark.parametrize("where", ["records", "checkpoint"])
def test_full_disk_mid_run_keeps_a_consistent_pair_and_resumes(finished, capsys, tmp_path, monkeypatch, where):
    """ENOSPC injected at the third block's write (of the records, or of the checkpoint after
    the records went in): the run stops with a message naming the disk and the last saved step;
    the files it leaves are readable, and --resume once 'space is freed' ends bit for bit where
    the uninterrupted run did."""
    _, scene, reference, _ = finished
    output = tmp_path / "full.h5"
    calls = collections.Counter()
    target = (H5MDWriter, "append_records") if where == "records" else (checkpoint_module, "save_checkpoint")
    original = getattr(*target)

    def fill_up(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(*args, **kwargs)

    monkeypatch.setattr(*target, fill_up)
    message = _refused(capsys, ["run", scene, "-o", str(output), "--no-progress"], "the disk is full",
                       "up to step", "are intact", "--resume")
    monkeypatch.undo()
    print(message, file=sys.__stdout__)
    partial = read_records(str(output), 200)
    assert 0 < len(partial.time) < len(read_records(reference, 200).time)
    assert not os.path.exists(f"{output}.ckpt.tmp")
    assert cli_main(["run", scene, "-o", str(output), "--no-progress", "--resume"]) == 0
    resumed, whole = read_records(str(output), 200), read_records(reference, 200)
    assert np.array_equal(resumed.step, whole.step)
    for name in ("kinetic_energy", "collisions", "elastic_energy"):
        assert np.array_equal(resumed.values[name], whole.values[name]), name
