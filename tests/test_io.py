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


KILL_SCRIPT = r"""
import json, os, pathlib, shutil, sys
import numpy as np
from hoopjax._io import ResultFiles

root = pathlib.Path(sys.argv[1])
MUTATORS = ("replace", "rename", "symlink", "link", "unlink", "mkdir", "rmdir", "fsync")

def commit(directory, run, extra=()):
    with ResultFiles(directory) as files:
        files.write_bytes("summary.json", json.dumps({"run": run}).encode())
        files.savez("results.npz", run=np.asarray(run))
        for name in extra:
            files.write_bytes(name, run.encode())

def state(directory):
    # What a reader can open; a link to a file that does not exist is a defect of its own.
    dangling = [p.name for p in directory.iterdir() if p.is_symlink() and not p.exists()]
    assert not dangling, dangling
    names = sorted(p.name for p in directory.iterdir() if not p.name.startswith(".") and p.exists())
    runs = {json.loads((directory / "summary.json").read_text())["run"] if "summary.json" in names else None,
            str(np.load(directory / "results.npz")["run"]) if "results.npz" in names else None}
    return names, runs

def killed_at(k, prepare, directory):
    if directory.exists():
        shutil.rmtree(directory)
    directory.mkdir()
    prepare(directory)
    pid = os.fork()
    if pid == 0:
        calls = [0]
        for name in MUTATORS:
            real = getattr(os, name)
            def wrapped(*a, _real=real, **kw):
                calls[0] += 1
                if calls[0] == k:
                    os._exit(9)  # as abrupt as SIGKILL: no cleanup runs
                return _real(*a, **kw)
            setattr(os, name, wrapped)
        commit(directory, "new", extra=("new-only.txt",))
        os._exit(0)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)

def legacy(directory):  # regular files from an older version
    (directory / "summary.json").write_text(json.dumps({"run": "old"}))
    np.savez(directory / "results.npz", run=np.asarray("old"))

def committed(directory):
    commit(directory, "old", extra=("old-only.txt",))

report = {}
for prepare in (legacy, committed):
    directory = root / prepare.__name__
    seen = []
    for k in range(1, 200):
        code = killed_at(k, prepare, directory)
        names, runs = state(directory)
        seen.append([code, names, sorted(map(str, runs))])
        if code == 0:
            break
    commit(directory, "later")  # a later commit cleans up what a kill left behind
    seen.append(sorted(os.listdir(directory / ".hoopjax-results" / "result")))
    report[prepare.__name__] = seen
print(json.dumps(report))
"""


def test_a_kill_at_any_instant_leaves_one_complete_result(tmp_path):
    """Kill the commit of a new result at every file-system call: the files always form the
    previous result or the new one, and the next commit clears what the kill left behind."""
    import json
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", KILL_SCRIPT, str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    old = {
        "legacy": (["results.npz", "summary.json"], ["old"]),
        "committed": (["old-only.txt", "results.npz", "summary.json"], ["old"]),
    }
    new = (["new-only.txt", "results.npz", "summary.json"], ["new"])
    # Between the switch of the current result and the link of a name it adds (or, before the
    # switch, after the unlink of a name it drops) the name set cannot change atomically with
    # the contents: a kill there shows the one result with that name missing, never a mix and
    # never a link to nothing; the next commit completes the folder.
    between = {
        "legacy": [(["results.npz", "summary.json"], ["new"])],
        "committed": [(["results.npz", "summary.json"], ["old"]), (["results.npz", "summary.json"], ["new"])],
    }
    for name, seen in report.items():
        *kills, leftovers = seen
        assert kills[-1][0] == 0 and len(kills) > 10, name  # the last run was not killed
        outcomes = []
        for code, names, runs in kills:
            outcomes.append((names, runs))
            assert (names, runs) in (old[name], new, *between[name]), (name, code, names, runs)
        assert outcomes.count(old[name]) > 2 and outcomes.count(new) > 1, name  # both sides seen
        assert len(leftovers) == 2 and "current" in leftovers, leftovers


def test_a_failed_result_keeps_the_previous_one(tmp_path):
    from hoopjax._io import ResultFiles

    with ResultFiles(tmp_path) as files:
        files.write_bytes("a.txt", b"1")
    with pytest.raises(RuntimeError, match="plot failed"), ResultFiles(tmp_path) as files:
        files.write_bytes("a.txt", b"2")
        raise RuntimeError("plot failed")
    assert (tmp_path / "a.txt").read_bytes() == b"1"
    assert len(os.listdir(tmp_path / ".hoopjax-results" / "result")) == 2
    # A folder holds one kind of result: another command refuses it before any work.
    ResultFiles.ensure_free(tmp_path, "result")
    with pytest.raises(ValueError, match="holds a result result; give another output folder"):
        ResultFiles.ensure_free(tmp_path, "sweep")
    with pytest.raises(ValueError, match="plain file name"), ResultFiles(tmp_path) as files:
        files.write_bytes("../escape.txt", b"x")


def test_a_failed_first_result_leaves_no_kind_that_would_refuse_another_command(tmp_path):
    from hoopjax._io import RESULTS_DIR, ResultFiles

    with pytest.raises(RuntimeError), ResultFiles(tmp_path, "reproduce") as files:
        files.write_bytes("a.txt", b"1")
        raise RuntimeError("the run failed")
    assert not (tmp_path / RESULTS_DIR / "reproduce").exists()
    ResultFiles.ensure_free(tmp_path, "sweep")  # once refused: "holds a reproduce result"


def test_two_commands_started_at_once_into_one_folder_leave_one_kind(tmp_path):
    from hoopjax._io import ResultFiles

    ResultFiles.ensure_free(tmp_path, "sweep")  # both pass the check before any work ...
    ResultFiles.ensure_free(tmp_path, "falsify")
    with ResultFiles(tmp_path, "sweep") as files:
        files.write_bytes("summary.json", b"{}")
    with (
        pytest.raises(ValueError, match="now holds a sweep result"),
        ResultFiles(tmp_path, "falsify") as files,
    ):
        files.write_bytes("worst.json", b"[]")  # ... and the second to commit is refused
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hoopjax-results", "summary.json"]


def test_a_failing_disk_on_a_folder_fsync_is_reported(tmp_path, monkeypatch):
    import errno

    from hoopjax._io import ResultFiles

    real = os.fsync

    def fsync(fd):
        if os.path.isdir(f"/proc/self/fd/{fd}"):
            raise OSError(errno.EIO, "Input/output error")
        return real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OSError, match="Input/output error"), ResultFiles(tmp_path) as files:
        files.write_bytes("a.txt", b"1")
    assert not (tmp_path / "a.txt").exists()


def test_a_killed_writers_temporaries_are_removed_by_the_next_write(tmp_path):
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True)
    stale = tmp_path / f".checkpoint.{int(dead.stdout)}-abc123.npz"
    stale.write_bytes(b"half")
    live = tmp_path / f".checkpoint.{os.getppid()}-def456.npz"  # a live writer's is kept
    live.write_bytes(b"busy")
    atomic_write_bytes(tmp_path / "checkpoint.npz", b"whole")
    assert sorted(p.name for p in tmp_path.iterdir()) == [live.name, "checkpoint.npz"]


def test_a_ctrl_c_during_a_commit_lands_after_it(tmp_path):
    import signal

    from hoopjax._io import ResultFiles

    with pytest.raises(KeyboardInterrupt), ResultFiles(tmp_path) as files:
        files.write_bytes("a.txt", b"1")
        files.write_bytes("b.txt", b"2")
        real = ResultFiles._switch

        def switch(self, target):
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C in the middle of the commit
            real(self, target)

        files._switch = switch.__get__(files)
    assert (tmp_path / "a.txt").read_bytes() == b"1" and (tmp_path / "b.txt").read_bytes() == b"2"


def test_a_ctrl_c_while_another_thread_commits_waits_for_the_commit(tmp_path):
    """The console script runs its command beside the main thread, whose Ctrl-C handler ends the
    process only once no commit is in progress (``commits_finished``)."""
    import threading
    import time

    from hoopjax._io import ResultFiles, commits_finished

    in_commit, events = threading.Event(), []

    def command():
        with ResultFiles(tmp_path) as files:
            files.write_bytes("a.txt", b"1")
            real = ResultFiles._switch

            def switch(self, target):
                in_commit.set()
                time.sleep(0.3)
                real(self, target)
                events.append("committed")

            files._switch = switch.__get__(files)

    worker = threading.Thread(target=command)
    worker.start()
    assert in_commit.wait(10)
    with commits_finished():  # what the handler does before it ends the process
        events.append("handler")
    worker.join()
    assert events == ["committed", "handler"] and (tmp_path / "a.txt").read_bytes() == b"1"
