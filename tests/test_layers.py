"""The packages import one way: environments <- experts <- studies <- training.

``legged_envs`` imports neither ``baselines`` nor ``train``; ``baselines`` (the experts) imports no
learning library (SB3, sb3-contrib, torch) and nothing of ``train``, the studies
(``train.studies``) included, so the core install runs every expert; the studies import no learning
library, not even through the modules of this repository they import (followed transitively), so
they run with the ``reports`` extra. Checked on the source with :mod:`ast`, so lazy imports inside
functions and ``importlib.import_module("...")`` calls with a literal name count too. Importing
``train`` itself or a study loads no learning library (checked in a fresh interpreter).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the learning libraries
LEARNING = {"stable_baselines3", "sb3_contrib", "torch"}
#: package -> modules it must not import (a name forbids the module and everything under it)
FORBIDDEN = {
    "legged_envs": {"baselines", "train"},
    "baselines": {"train", "train.studies", *LEARNING},
    "train.studies": LEARNING,
}
#: the packages of this repository whose imports are followed (as files under ROOT)
LOCAL = ("legged_envs", "baselines", "train")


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


def forbidden(name: str, rules: set[str]) -> bool:
    """Whether module ``name`` is one of ``rules`` or inside one of them."""
    return any(name == rule or name.startswith(rule + ".") for rule in rules)


def module_file(name: str, root: Path = ROOT) -> Path | None:
    """The source file of a module of this repository (None: not one, e.g. a library)."""
    if name.split(".")[0] not in LOCAL:
        return None
    base = root.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def submodules_imported(path: Path, root: Path = ROOT) -> list[str]:
    """The ``package.name`` of every ``from package import name`` in the file (``name`` may be a
    module of the package, which :func:`imported_modules` does not name)."""
    package = path.relative_to(root).with_suffix("").parts[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package[: len(package) - node.level + 1], *([node.module] if node.module else [])])
            found += [f"{base}.{alias.name}" for alias in node.names]
    return found


def import_closure(files: list[Path], root: Path = ROOT) -> dict[str, str]:
    """Every module the files import, following the imports of this repository's modules: module
    -> the first ``file:line`` found importing it."""
    seen: dict[str, str] = {}
    todo = list(files)
    done: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in done:
            continue
        done.add(path)
        for line, name in imported_modules(path, root):
            seen.setdefault(name, f"{path.relative_to(root)}:{line}")
        names = [name for _, name in imported_modules(path, root)] + submodules_imported(path, root)
        todo += [target for target in map(lambda name: module_file(name, root), names) if target is not None]
    return seen


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_packages_import_one_way(package):
    files = sorted(ROOT.joinpath(*package.split(".")).rglob("*.py"))
    assert files, f"no modules found under {package}"
    offending = [
        f"{path.relative_to(ROOT)}:{line} imports {name}"
        for path in files
        for line, name in imported_modules(path)
        if forbidden(name, FORBIDDEN[package])
    ]
    assert offending == []


def test_the_studies_import_no_learning_library_through_other_modules():
    closure = import_closure(sorted((ROOT / "train" / "studies").rglob("*.py")))
    assert any(name.startswith("legged_envs") for name in closure)  # the closure is followed
    assert sorted(f"{where} imports {name}" for name, where in closure.items() if forbidden(name, LEARNING)) == []


def test_importing_train_and_the_studies_loads_no_learning_library():
    modules = ["train", "train.studies", "train.studies.harness", "train.studies.paper_check"]
    modules += [
        f"train.studies.quadruped.{p.stem}" for p in sorted((ROOT / "train/studies/quadruped").glob("[!_]*.py"))
    ]
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {sorted(LEARNING)!r}))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_check_sees_lazy_and_relative_imports(tmp_path):
    module = tmp_path / "pkg" / "sub" / "m.py"
    module.parent.mkdir(parents=True)
    module.write_text(
        "def f():\n    import torch\n    from .. import x\n    importlib.import_module('baselines.y')\n",
        encoding="utf-8",
    )
    assert imported_modules(module, root=tmp_path) == [(2, "torch"), (3, "pkg"), (4, "baselines.y")]


def test_the_closure_follows_this_repositorys_modules(tmp_path):
    (tmp_path / "train" / "studies").mkdir(parents=True)
    (tmp_path / "train" / "__init__.py").write_text("", encoding="utf-8")
    (tmp_path / "train" / "studies" / "__init__.py").write_text("", encoding="utf-8")
    (tmp_path / "train" / "studies" / "s.py").write_text("from train import helper\n", encoding="utf-8")
    (tmp_path / "train" / "helper.py").write_text("def f():\n    import torch.nn\n", encoding="utf-8")
    closure = import_closure([tmp_path / "train" / "studies" / "s.py"], root=tmp_path)
    assert closure["torch.nn"] == "train/helper.py:2" and forbidden("torch.nn", LEARNING)
    assert not forbidden("torchvision", LEARNING) and forbidden("train.studies.x", {"train.studies"})
