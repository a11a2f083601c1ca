"""Atomic file writes: the one implementation the package uses.

A file is written to a temporary file in its own directory, flushed and fsynced, then
``os.replace``-d onto its name, and the directory is fsynced so that the rename itself is
durable. A reader therefore sees the old file or the new one, never a part of either, and a
writer killed at any moment leaves no temporary file behind (it is removed on any exception,
``KeyboardInterrupt`` included).

The temporary file is created with ``os.open(..., 0o666)``, as ``open()`` creates files, so
the written file gets mode ``0o666 & ~umask`` (and the directory's default ACL, if any): run
files are as readable to colleagues as any other file (``tempfile.mkstemp`` would make them
``0o600``).
"""

from __future__ import annotations

import json
import math
import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

__all__ = ["atomic_write_bytes", "atomic_write_json", "atomic_write_text", "fsync_dir", "json_default"]


def _create_temporary(path: Path) -> tuple[int, Path]:
    """A new, empty file next to ``path`` (``.<name>.<random>.tmp``), opened for writing."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), tmp
        except FileExistsError:  # pragma: no cover - 48 random bits collided
            continue


def fsync_dir(directory: Path) -> None:
    """Make the latest renames in ``directory`` durable (where the platform allows it)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover - no directory handles on this platform
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - some file systems refuse directory fsync
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike, write: bytes | Callable[[BinaryIO], Any]) -> None:
    """Write ``path`` atomically: ``write`` is the content, or a function that writes it to a binary file.

    The parent directory is created if needed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temporary(path)
    try:
        with os.fdopen(fd, "wb") as f:
            if isinstance(write, bytes | bytearray | memoryview):
                f.write(write)
            else:
                write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode())


def json_default(obj: Any) -> Any:
    """``json.dumps``'s ``default`` for NumPy scalars and arrays and paths."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def strict_json(obj: Any) -> Any:
    """``obj`` with NumPy values as Python ones and every NaN or infinite float as None, so that it
    is strict JSON (``json.dumps`` writes a bare ``NaN`` otherwise, which other readers refuse)."""
    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def atomic_write_json(path: str | os.PathLike, obj: Any, *, indent: int = 2, sort_keys: bool = True) -> None:
    """Write ``obj`` as strict JSON (:func:`strict_json`: NaN as null; NumPy values and paths
    converted; a final newline) to ``path`` atomically."""
    text = json.dumps(strict_json(obj), indent=indent, sort_keys=sort_keys, default=json_default, allow_nan=False)
    atomic_write_text(path, text + "\n")
