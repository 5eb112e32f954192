"""Atomic writes: a failure mid-write leaves the previous file intact and no temporary file."""

import os

import numpy as np
import pytest

from hoopjax.utils import atomic_savez, atomic_write_bytes


def test_a_failed_write_keeps_the_old_file_and_leaves_nothing_behind(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    atomic_write_bytes(target, b"old")

    def fail(fd):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_atomic_savez_round_trips_and_replaces(tmp_path):
    target = tmp_path / "sub" / "results.npz"
    atomic_savez(target, a=np.arange(3))
    atomic_savez(target, a=np.arange(5))
    assert np.load(target)["a"].tolist() == [0, 1, 2, 3, 4]
    assert [p.name for p in target.parent.iterdir()] == ["results.npz"]
