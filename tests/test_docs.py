"""The documentation site builds with warnings as errors (mkdocs --strict): every page, link,
generated scene reference and API docstring of the site is checked on every CI run."""

import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_docs_site_builds_strictly(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert done.returncode == 0, done.stderr[-4000:]
    reference = (tmp_path / "site" / "reference" / "scene" / "index.html").read_text()
    # the scene reference is generated from the section dataclasses: every section is there
    for section in ("particles", "boundary", "contact", "long_range", "central", "ring", "integration", "output",
                    "ensemble"):
        assert f"[{section}]" in reference
    assert "kepler_ring" in reference and "tolerance" in reference


def test_readme_is_a_front_door():
    assert len((ROOT / "README.md").read_bytes()) <= 8 * 1024
