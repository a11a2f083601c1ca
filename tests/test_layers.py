"""The packages import one way: environments <- experts <- training.

``legged_envs`` imports neither ``baselines`` nor ``train``; ``baselines`` imports no learning
library (SB3, sb3-contrib, torch), so the core install runs every expert. Checked on the source
with :mod:`ast`, so lazy imports inside functions and ``importlib.import_module("...")`` calls
with a literal name count too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: package -> top-level modules it must not import
FORBIDDEN = {
    "legged_envs": {"baselines", "train"},
    "baselines": {"train", "stable_baselines3", "sb3_contrib", "torch"},
}


def imported_modules(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file under ``root``, at any depth."""
    package = path.relative_to(root).with_suffix("").parts[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved inside the package, never above it
                base = ".".join(package[: len(package) - node.level + 1])
                found.append((node.lineno, f"{base}.{node.module}" if node.module else base))
            else:
                found.append((node.lineno, node.module))
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            found.append((node.lineno, node.args[0].value))
    return found


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_packages_import_one_way(package):
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, f"no modules found under {package}/"
    offending = [
        f"{path.relative_to(ROOT)}:{line} imports {name}"
        for path in files
        for line, name in imported_modules(path)
        if name.split(".")[0] in FORBIDDEN[package]
    ]
    assert offending == []


def test_the_check_sees_lazy_and_relative_imports(tmp_path):
    module = tmp_path / "pkg" / "sub" / "m.py"
    module.parent.mkdir(parents=True)
    module.write_text(
        "def f():\n    import torch\n    from .. import x\n    importlib.import_module('baselines.y')\n",
        encoding="utf-8",
    )
    assert imported_modules(module, root=tmp_path) == [(2, "torch"), (3, "pkg"), (4, "baselines.y")]
