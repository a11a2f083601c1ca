"""The packages import one way: environments <- experts <- studies <- training.

The distribution installs one top-level name, ``legged_envs``: the folders ``baselines/`` and
``train/`` install as ``legged_envs.baselines`` (the experts) and ``legged_envs.train`` (training,
the studies under ``legged_envs.train.studies``). The core (the folder ``legged_envs/``) imports
neither; ``legged_envs.baselines`` imports no learning library (SB3, sb3-contrib, torch) and nothing
of ``legged_envs.train``, so the core install runs every expert; the studies import no learning
library, not even through the modules of this repository they import (followed transitively), so
they run with the ``reports`` extra. Checked on the source with :mod:`ast`, so lazy imports inside
functions and ``importlib.import_module("...")`` calls with a literal name count too. Importing
``legged_envs.train`` itself or a study loads no learning library (checked in a fresh interpreter),
and a user's own ``train.py`` or ``baselines.py`` in the working directory shadows nothing of the suite.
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
    "legged_envs": {"legged_envs.baselines", "legged_envs.train"},
    "legged_envs.baselines": {"legged_envs.train", *LEARNING},
    "legged_envs.train.studies": LEARNING,
}
#: where this repository's installed packages live (pyproject.toml's package-dir), longest first
FOLDERS = {"legged_envs.baselines": "baselines", "legged_envs.train": "train", "legged_envs": "legged_envs"}


def module_name(path: Path, root: Path = ROOT) -> str:
    """The installed module name of a file of this repository (``baselines/x.py``: ``legged_envs.baselines.x``)."""
    parts = path.relative_to(root).with_suffix("").parts
    folder = {value: key for key, value in FOLDERS.items()}.get(parts[0], parts[0])
    return ".".join([folder, *parts[1:]])


def folder_of(name: str, root: Path = ROOT) -> Path | None:
    """The folder or file stem of module ``name`` of this repository (None: a library's)."""
    for prefix, folder in FOLDERS.items():
        if name == prefix or name.startswith(prefix + "."):
            return root.joinpath(folder, *name[len(prefix) :].split(".")[1:])
    return None


def imported_modules(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file under ``root``, at any depth."""
    package = module_name(path, root).split(".")[:-1]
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
    base = folder_of(name, root)
    if base is None:
        return None
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def submodules_imported(path: Path, root: Path = ROOT) -> list[str]:
    """The ``package.name`` of every ``from package import name`` in the file (``name`` may be a
    module of the package, which :func:`imported_modules` does not name)."""
    package = module_name(path, root).split(".")[:-1]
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
    files = sorted(folder_of(package).rglob("*.py"))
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


#: training's SB3-free report plumbing: the renderers of legged-evaluate and legged-benchmark, the
#: gait plots, the videos and the statistics (they live beside the commands that call them)
PLUMBING = ("evaluate_report.py", "benchmark_report.py", "reporting.py", "gait_plots", "video.py", "stats.py")


def test_the_report_plumbing_imports_no_learning_library_through_other_modules():
    files = [
        p for name in PLUMBING for p in sorted((ROOT / "train").glob(name if name.endswith(".py") else f"{name}/*.py"))
    ]
    assert len(files) >= len(PLUMBING)
    closure = import_closure(files)
    assert sorted(f"{where} imports {name}" for name, where in closure.items() if forbidden(name, LEARNING)) == []


def test_importing_train_and_the_studies_loads_no_learning_library():
    modules = [
        "legged_envs.train",
        "legged_envs.train.studies",
        "legged_envs.train.studies.harness",
        "legged_envs.train.studies.paper_check",
    ]
    modules += [
        f"legged_envs.train.studies.{robot}.{p.stem}"
        for robot in ("quadruped", "rabbit")
        for p in sorted((ROOT / "train/studies" / robot).glob("[!_]*.py"))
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
        "def f():\n    import torch\n    from .. import x\n    importlib.import_module('legged_envs.baselines.y')\n",
        encoding="utf-8",
    )
    assert imported_modules(module, root=tmp_path) == [(2, "torch"), (3, "pkg"), (4, "legged_envs.baselines.y")]


def test_the_closure_follows_this_repositorys_modules(tmp_path):
    (tmp_path / "train" / "studies").mkdir(parents=True)
    (tmp_path / "train" / "__init__.py").write_text("", encoding="utf-8")
    (tmp_path / "train" / "studies" / "__init__.py").write_text("", encoding="utf-8")
    (tmp_path / "train" / "studies" / "s.py").write_text("from legged_envs.train import helper\n", encoding="utf-8")
    (tmp_path / "train" / "helper.py").write_text("def f():\n    import torch.nn\n", encoding="utf-8")
    closure = import_closure([tmp_path / "train" / "studies" / "s.py"], root=tmp_path)
    assert closure["torch.nn"] == "train/helper.py:2" and forbidden("torch.nn", LEARNING)
    assert not forbidden("torchvision", LEARNING) and forbidden(
        "legged_envs.train.studies.x", {"legged_envs.train.studies"}
    )


def test_a_users_own_train_and_baselines_modules_shadow_nothing(tmp_path):
    for name in ("train", "baselines"):
        (tmp_path / f"{name}.py").write_text("raise SystemExit('the user module was imported')\n", encoding="utf-8")
    code = (
        "import legged_envs.train.train, legged_envs.baselines, legged_envs.train.studies.paper_check\n"
        "print(legged_envs.baselines.make_expert.__module__)"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert (out.returncode, out.stdout.strip()) == (0, "legged_envs.baselines"), out.stderr
