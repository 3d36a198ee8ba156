"""The layering of docs/architecture.md, held against the code: every import inside the package
(at module level or inside a function) points to the same layer or a lower one, and the module
map names every folder that exists."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from tests.helpers import REPO

PACKAGE = REPO / "usd_artbody"

# Lowest first. A module of a layer may import its own layer and any layer below it.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    # the primitives every layer may use: errors, progress, rotation maths, Sdf-level writes
    (
        "base",
        (
            "errors",
            "progress",
            "kinematics.rotations",
            "stage.authoring",
            "stage.safe_output",
            "stage.stage_lock",
            "stage.matrices",
            "model.schema",
        ),
    ),
    # the model: the body, its joint types and specs, and its kinematics (DESIGN: "the model
    # (body, joint types, kinematics, skinning)"), the built-in templates
    ("model", ("model", "kinematics", "templates")),
    # peers over the model: reading and writing files, animation, binding, the rest of the USD
    # boundary, physics
    ("core", ("formats", "animation", "binding", "stage", "physics")),
    ("commands", ("commands",)),
    ("services", ("fileformat",)),
    # the doors: the CLI and its script runner, the shell, usdview, the browser editor, and
    # batch (a recipe of script lines over many inputs)
    ("frontends", ("frontends", "batch")),
]


def _layer_of(dotted: str) -> int:
    """The layer of ``usd_artbody.<dotted>`` (the longest prefix listed wins)."""
    best, rank = -1, -1
    for k, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (dotted == p or dotted.startswith(p + ".")) and len(p) > best:
                best, rank = len(p), k
    return rank


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "usd_artbody":
                out += [(node.lineno, a.name) for a in node.names]
            elif node.module.startswith("usd_artbody."):
                out.append((node.lineno, node.module.removeprefix("usd_artbody.")))
        elif isinstance(node, ast.Import):
            out += [
                (node.lineno, a.name.removeprefix("usd_artbody."))
                for a in node.names
                if a.name.startswith("usd_artbody.")
            ]
    return out


def test_every_import_points_down() -> None:
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).with_suffix("")
        if rel.parts == ("__init__",):
            continue  # the package root re-exports the public API
        me = ".".join(p for p in rel.parts if p != "__init__")
        mine = _layer_of(me)
        assert mine >= 0, f"{me} is in no layer of docs/architecture.md"
        for line, target in _imports(path):
            theirs = _layer_of(target)
            if theirs > mine:
                upward.append(
                    f"{me}:{line} ({LAYERS[mine][0]}) imports {target} ({LAYERS[theirs][0]})"
                )
    assert upward == []


def test_the_layering_can_fail() -> None:
    """A model module importing a command would be caught."""
    assert _layer_of("model.body") < _layer_of("commands.registry")
    assert _layer_of("stage.authoring") < _layer_of("model.body") < _layer_of("stage.usdskel")


def test_the_module_map_names_every_folder() -> None:
    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    mapped = set(re.findall(r"^([a-z_]+)/ ", text, flags=re.M))
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert folders <= mapped, sorted(folders - mapped)
