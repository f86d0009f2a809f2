"""The package's layers hold: no module imports a module of a higher layer.

Every ``import`` and ``from ... import`` of every module under ``src/dmpkit`` is read with
:mod:`ast` (at module level, inside functions, under ``if TYPE_CHECKING:``: all of them), each
module is mapped to its layer by the longest matching prefix of :data:`LAYERS`, and an import of a
higher layer fails the test with the file and line that make it. The same table is written in
CONTRIBUTING.md; the test checks that the two agree.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "src"
PACKAGE = SOURCE / "dmpkit"

#: Layers from the bottom up: a module may import modules of its own layer and of the layers
#: before it, never of a later one. A module belongs to the layer of its longest matching prefix.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "core types",
        (
            "dmpkit._validation",
            "dmpkit._version",
            "dmpkit._jit",
            "dmpkit._estimator",
            "dmpkit.data.trajectory",
            "dmpkit.data.differentiation",
            "dmpkit.data.resampling",
        ),
    ),
    ("numerics", ("dmpkit.numerics",)),
    ("learning", ("dmpkit.learning",)),
    ("primitives", ("dmpkit.primitives",)),
    ("differentiable", ("dmpkit.differentiable",)),
    ("io", ("dmpkit.data.io", "dmpkit.data.jsonfile", "dmpkit.data.modelfile", "dmpkit.data.lasa",
            "dmpkit.data.modeltypes", "dmpkit.data.bags", "dmpkit.data.hdf5", "dmpkit.data.frames",
            "dmpkit.data.recordings")),
    ("policy", ("dmpkit.policy", "dmpkit.policy.gym")),
    ("robot", ("dmpkit.robot",)),
    ("experiments", ("dmpkit.experiments",)),
    ("interface", ("dmpkit.interface", "dmpkit.cli")),
    ("package root", ("dmpkit",)),
)

#: Package ``__init__`` modules that sit lower than their prefix says (exact names only):
#: ``dmpkit.data`` re-exports :class:`~dmpkit.data.trajectory.Trajectory` and nothing else.
EXACT = {"dmpkit.data": "core types"}

LAYER_INDEX = {name: i for i, (name, _) in enumerate(LAYERS)}


def layer_of(module: str) -> int:
    """Return the index in :data:`LAYERS` of a dotted module name (longest prefix wins)."""
    if module in EXACT:
        return LAYER_INDEX[EXACT[module]]
    best: tuple[int, int] | None = None
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                if best is None or len(prefix) > best[0]:
                    best = (len(prefix), index)
    if best is None:
        raise ValueError(f"module {module} is in no layer")
    return best[1]


def module_name(path: Path, source: Path = SOURCE) -> str:
    parts = list(path.relative_to(source).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def is_module(dotted: str, source: Path = SOURCE) -> bool:
    """Whether ``dotted`` names a module or package of the source tree."""
    base = source.joinpath(*dotted.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imported_modules(path: Path, source: Path = SOURCE):
    """Yield ``(line, imported module)`` for every import in the file at ``path``."""
    module = module_name(path, source)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - (node.level - 1)])
                origin = f"{base}.{node.module}" if node.module else base
            else:
                origin = node.module or ""
            for alias in node.names:
                # ``from dmpkit.numerics import quaternion`` imports a module; ``from
                # dmpkit.data import Trajectory`` a name of the package dmpkit.data.
                full = f"{origin}.{alias.name}"
                yield node.lineno, full if is_module(full, source) else origin


def source_files() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def upward_imports() -> list[str]:
    problems = []
    for path in source_files():
        here = module_name(path)
        mine = layer_of(here)
        for line, target in imported_modules(path):
            if target != "dmpkit" and not target.startswith("dmpkit."):
                continue
            theirs = layer_of(target)
            if theirs > mine:
                problems.append(
                    f"{path.relative_to(ROOT)}:{line}: {here} ({LAYERS[mine][0]}) imports "
                    f"{target} ({LAYERS[theirs][0]})"
                )
    return problems


@pytest.mark.slow
def test_no_module_imports_a_higher_layer():
    problems = upward_imports()
    assert not problems, "imports that go up a layer:\n" + "\n".join(problems)


def test_the_walker_sees_imports_inside_functions_and_relative_ones(tmp_path):
    # A fake package tree: a primitive that imports the io layer inside a function, and a
    # relative import of a module; both must be found with their lines.
    pkg = tmp_path / "dmpkit"
    (pkg / "primitives").mkdir(parents=True)
    (pkg / "data").mkdir()
    for init in (pkg, pkg / "primitives", pkg / "data"):
        (init / "__init__.py").write_text("")
    (pkg / "data" / "modelfile.py").write_text("")
    (pkg / "primitives" / "other.py").write_text("")
    bad = pkg / "primitives" / "bad.py"
    bad.write_text(
        "import numpy\n"
        "from . import other\n"
        "def f():\n"
        "    from dmpkit.data.modelfile import save_model\n"
        "    return save_model\n"
    )
    found = list(imported_modules(bad, tmp_path))
    assert (2, "dmpkit.primitives.other") in found
    assert (4, "dmpkit.data.modelfile") in found
    assert layer_of("dmpkit.data.modelfile") > layer_of("dmpkit.primitives.bad")


@pytest.mark.parametrize(
    ("module", "layer"),
    [
        ("dmpkit.data.trajectory", "core types"),
        ("dmpkit.data", "core types"),
        ("dmpkit.data.modeltypes", "io"),
        ("dmpkit.primitives.rhythmic_dmp", "primitives"),
        ("dmpkit.interface.figures", "interface"),
        ("dmpkit.cli", "interface"),
        ("dmpkit", "package root"),
    ],
)
def test_longest_prefix_decides_the_layer(module, layer):
    assert LAYERS[layer_of(module)][0] == layer


def test_every_prefix_of_the_table_names_a_module():
    for _, prefixes in LAYERS:
        for prefix in prefixes:
            assert is_module(prefix), f"{prefix} is in the layer table but not in src/"


def test_contributing_has_the_same_table():
    text = (ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8")
    section = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")][2:]
    table = []
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        table.append((cells[0], tuple(re.findall(r"`(dmpkit[\w.]*)`", cells[1]))))
    expected = [
        (name, prefixes + tuple(m for m, layer in EXACT.items() if layer == name))
        for name, prefixes in LAYERS
    ]
    assert table == expected
