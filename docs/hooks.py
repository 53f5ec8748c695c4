"""mkdocs hooks: the scene reference generated from granjax.scenes.scene, and the committed
experiment summaries (experiments/results/*/NAME.md with their figures) as pages.

The scene reference is read from the section dataclasses' source (default, unit and range live
on each field's line, as the code keeps them), so it cannot drift from what the code accepts.
"""

import dataclasses
import inspect
import pathlib
import re
import sys

from mkdocs.structure.files import File

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the checkout's granjax, installed or not
FIELD = re.compile(r"^\s+(\w+): [\w |]+ = (.+?)\s+# (.*)$")


def scene_reference():
    """Markdown of every scene section: key, default and meaning (units, allowed values)."""
    import granjax.scenes.scene as scene_module

    lines = [
        "# Scene reference",
        "",
        "A scene is a TOML file of sections; every key is optional and has the default shown.",
        "Unknown sections or keys, wrong types and values out of range are refused with an error",
        "that names the key, the value and what is allowed. This page is generated from",
        "`granjax/scenes/scene.py`, so it lists exactly what the code accepts.",
        "",
    ]
    from granjax.registry import long_range_method, long_range_methods

    for section in dataclasses.fields(scene_module.Scene):
        if section.name == "name":
            continue
        cls = section.type if isinstance(section.type, type) else getattr(scene_module, section.type)
        lines += [f"## `[{section.name}]`", ""]
        if section.name == "long_range":
            lines += ["The keys every method shares:", ""]
        lines += key_table(cls)
        if section.name == "long_range":
            lines += ["Each method's own keys sit in the same table (a key of another method is refused):", ""]
            for method in long_range_methods()[1:]:
                settings = long_range_method(method).settings
                if dataclasses.fields(settings):
                    lines += [f"### `method = \"{method}\"`", ""] + key_table(settings)
        lines += [
        "## Rings",
        "",
        "A planetary ring (thesis ch. 5) is an ordinary scene: `boundary.kind = \"walls\"` with a",
        "`boundary.box`, a `[central]` body, `particles.placement = \"kepler_ring\"` with its `[ring]`",
        "section, flat HLC or direct self-gravity (`long_range.thesis_c` = c_e < 0) and the energy",
        "watchdog. `granjax.rings.thesis_ring(**changes).to_scene()` builds the thesis's ring;",
        "ring files in the flat `[ring]` + `[run]` layout of earlier versions (every field of",
        "`granjax.rings.RingScene`, and `orbits`, `record_every`, `snapshots`) still load and run",
        "with `granjax run` (or its alias `granjax ring`).",
        "",
    ]
    return "\n".join(lines)


def key_table(cls):
    """Markdown table rows (key, default, meaning) of a section or settings dataclass, read from
    the comment on each field's line."""
    rows, defaults = ["| key | default | meaning |", "|---|---|---|"], cls()
    for source_line in inspect.getsource(cls).splitlines():
        match = FIELD.match(source_line)
        if match and match.group(1) != "settings":
            key, _, meaning = match.groups()
            rows.append(f"| `{key}` | `{toml_value(getattr(defaults, key))}` | {meaning.replace('|', '&#124;')} |")
    return rows + [""]


def toml_value(value):
    """``value`` as TOML writes it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(toml_value(x) for x in value) + "]"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def on_files(files, config):
    files.append(File.generated(config, "reference/scene.md", content=scene_reference()))
    for folder, summary, figures in experiment_results():
        text = summary.read_text() + "".join(f"\n\n![{png.stem}]({png.name})" for png in figures)
        files.append(File.generated(config, f"experiments/{folder}/{summary.name}", content=text))
        for png in figures:
            files.append(File.generated(config, f"experiments/{folder}/{png.name}", content=png.read_bytes()))
    return files


def experiment_results():
    """(folder, summary .md, figures .png) of every committed experiment result, nested result
    folders (one per N of a thesis-size run, say) included, ``folder`` relative to the results."""
    results = ROOT / "experiments" / "results"
    for summary in sorted(results.rglob("*.md")):
        folder = summary.parent
        yield folder.relative_to(results).as_posix(), summary, sorted(folder.glob("*.png"))
