"""Atomic writes: content, the umask honoured like open(), nothing left behind when interrupted."""

from __future__ import annotations

import json
import os
import stat
from contextlib import contextmanager

import numpy as np
import pytest

from legged_envs.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text


@contextmanager
def umask(mask: int):
    old = os.umask(mask)
    try:
        yield
    finally:
        os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077])
def test_written_files_get_the_mode_open_would_give(tmp_path, mask):
    with umask(mask):
        atomic_write_text(tmp_path / "a.txt", "atomic")
        with open(tmp_path / "b.txt", "w") as f:
            f.write("plain")
    mode = stat.S_IMODE((tmp_path / "a.txt").stat().st_mode)
    assert mode == stat.S_IMODE((tmp_path / "b.txt").stat().st_mode) == 0o666 & ~mask


def test_content_and_replacement(tmp_path):
    path = tmp_path / "sub" / "data.json"  # the directory is created
    atomic_write_json(path, {"b": np.float64(1.5), "a": np.arange(3), "p": tmp_path})
    assert json.loads(path.read_text()) == {"a": [0, 1, 2], "b": 1.5, "p": str(tmp_path)}
    assert path.read_text().endswith("\n") and path.read_text().index('"a"') < path.read_text().index('"b"')
    atomic_write_bytes(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    atomic_write_bytes(path, lambda f: f.write(b"from a writer"))
    assert path.read_bytes() == b"from a writer"
    assert os.listdir(path.parent) == ["data.json"]


def test_an_interrupted_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "model.zip"
    atomic_write_bytes(path, b"old")

    def dying(f):
        f.write(b"half")
        raise KeyboardInterrupt("killed mid-write")

    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(path, dying)
    assert path.read_bytes() == b"old" and os.listdir(tmp_path) == ["model.zip"]
    with pytest.raises(TypeError, match="not JSON serializable: object"):
        atomic_write_json(path, {"x": object()})
    assert path.read_bytes() == b"old" and os.listdir(tmp_path) == ["model.zip"]
