"""Atomic file writes: an interruption leaves the previous file intact and no temporary behind.

Each file is written to a unique temporary name in its own folder, flushed and
fsynced, then renamed over the target (a rename within one file system is
atomic on POSIX). A result made of several files is committed as a whole by
:class:`ResultFiles`.
"""

from __future__ import annotations

import contextlib
import errno
import io
import math
import os
import pathlib
import re
import shutil
import signal
import tempfile
import threading
import uuid

import numpy as np


def _permissions(directory: bool = False) -> int:
    """What ``open``/``mkdir`` would give under the current umask (temporary names get 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return (0o777 if directory else 0o666) & ~mask


#: Held by a commit outside the main thread (the command line runs its command in a thread of
#: its own): the main thread's Ctrl-C handler takes it before it ends the process
#: (:func:`commits_finished`). Reentrant: a second Ctrl-C runs the handler again while the first
#: holds it.
_COMMITTING = threading.RLock()


@contextlib.contextmanager
def commits_finished():
    """Wait, inside the block, until no commit of another thread is in progress, and start none."""
    with _COMMITTING:
        yield


@contextlib.contextmanager
def interrupts_deferred():
    """Hold a Ctrl-C (SIGINT) that arrives inside the block until the block ends, so that a
    commit finishes before the interruption takes effect; then the handler that was in place
    runs (Python's raises KeyboardInterrupt). Outside the main thread, whose handler is the one
    that acts, the block holds the lock that handler waits for (:func:`commits_finished`)."""
    if threading.current_thread() is not threading.main_thread():
        with _COMMITTING:
            yield
        return
    if signal.getsignal(signal.SIGINT) is None:
        yield  # a handler not installed from Python: nothing to defer
        return
    held = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: held.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if held and callable(previous):
            previous(signal.SIGINT, held[-1])
        elif held and previous == signal.SIG_DFL:
            raise KeyboardInterrupt


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def read_npz(path) -> dict:
    """Every array of the ``.npz`` file ``path``, read in full (no pickled objects).

    Raises ``ValueError`` whose message is a short reason (empty, a directory, not an npz
    archive, truncated, an unreadable array), for the caller to prefix with what the file is.
    """
    import zipfile

    path = pathlib.Path(path)
    if path.is_dir():
        raise ValueError("it is a directory")
    if not path.exists():
        raise ValueError("no such file")
    if path.stat().st_size == 0:
        raise ValueError("the file is empty")
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError("a single array, not an npz archive")
        with data:
            return {name: np.asarray(data[name]) for name in data.files}
    except zipfile.BadZipFile:
        raise ValueError("not an npz archive, or truncated") from None
    except (OSError, EOFError, KeyError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ValueError(f"unreadable: {reason}") from None
    except ValueError as err:
        reason = "not an npz archive" if "pickle" in str(err) else str(err).splitlines()[0]
        raise ValueError(reason) from None


def rounded(value, digits: int = 6):
    """``value`` (nested dicts and lists) with every float rounded to ``digits`` significant
    digits, so that JSON shows 30.0, not float32's 30.000001907."""
    if isinstance(value, dict):
        return {k: rounded(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [rounded(v, digits) for v in value]
    if isinstance(value, float) and value == value and abs(value) != float("inf"):
        return float(f"{value:.{digits}g}")
    return value


def finite_or_none(value):
    """``value`` (nested dicts, lists and tuples) with every non-finite float replaced by None,
    so that it is valid JSON (``json.dumps`` would write NaN and Infinity)."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` (same suffix) for a writer that needs a file
    name; on success it is fsynced and renamed over ``path``, on failure removed."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_dead_temporaries(path)
    # The writer's pid in the name: a later write removes the temporaries of killed writers.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.{os.getpid()}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        os.chmod(tmp, _permissions())
        yield pathlib.Path(tmp)
        with interrupts_deferred():
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _remove_dead_temporaries(path: pathlib.Path) -> None:
    """Temporaries of ``path`` left by writers that were killed (their pid is gone)."""
    pattern = re.compile(rf"^\.{re.escape(path.stem)}\.(\d+)-[^/]*{re.escape(path.suffix)}$")
    try:
        entries = os.listdir(path.parent)
    except OSError:
        return
    for entry in entries:
        match = pattern.match(entry)
        pid = int(match.group(1)) if match else None
        if pid is not None and pid != os.getpid() and not _alive_pid(pid):
            with contextlib.suppress(OSError):
                os.unlink(path.parent / entry)


def atomic_savez(path, **arrays) -> None:
    """``np.savez`` of ``arrays``, written atomically to ``path``."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def atomic_savefig(fig, path, **kwargs) -> None:
    """``fig.savefig`` to ``path`` (format from its suffix), written atomically."""
    path = pathlib.Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", **kwargs)
    atomic_write_bytes(path, buffer.getvalue())


#: The hidden folder that holds the committed versions of a multi-file result.
RESULTS_DIR = ".hoopjax-results"
_CURRENT = "current"


class ResultFiles:
    """Files that appear in ``directory`` together, or not at all.

    ``with ResultFiles(out) as files: files.write_bytes("summary.json", ...); files.savez(...)``
    writes every file into a fresh folder ``out/.hoopjax-results/run-XXXX`` and, when the
    block ends without an exception, commits them with one atomic rename: the link
    ``out/.hoopjax-results/current`` is switched to the new folder. Each public name
    ``out/NAME`` is a symbolic link to ``.hoopjax-results/current/NAME``, so a reader, and a
    kill at any instant, sees either the previous complete result or the new one, never a
    mix. Names of the previous result that the new one lacks disappear with the switch.
    An exception discards the new files and keeps the previous result. Where symbolic links
    are not available, each file is replaced atomically on its own.
    """

    def __init__(self, directory, kind: str = "result"):
        self.directory = pathlib.Path(directory)
        self.kind = kind
        self.names: list[str] = []
        self._root = self.directory / RESULTS_DIR / kind
        self._stage: pathlib.Path | None = None

    @staticmethod
    def ensure_free(directory, kind: str) -> None:
        """Refuse, before any work, a folder that holds another command's result: their names
        could overlap (summary.json) and a mix would follow. One-line ``ValueError``."""
        others = [k for k in _committed_kinds(pathlib.Path(directory)) if k != kind]
        if others:
            raise ValueError(f"{directory} holds a {others[0]} result; give another output folder")

    def __enter__(self) -> ResultFiles:
        if pathlib.Path(self.kind).name != self.kind or self.kind in ("", ".", ".."):
            raise ValueError(f"a result kind needs a plain name, got {self.kind!r}")
        with _locked(self.directory / RESULTS_DIR):  # a failed writer's cleanup cannot remove _root now
            self._root.mkdir(parents=True, exist_ok=True)
            # The writer's pid names its stage: a later commit removes the stages of dead writers only.
            self._stage = pathlib.Path(tempfile.mkdtemp(prefix=f"run-{os.getpid()}-", dir=self._root))
        os.chmod(self._stage, _permissions(directory=True))
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._discard()
            return
        try:
            # The lock first: a Ctrl-C while waiting for another writer's commit acts at once.
            with _locked(self.directory / RESULTS_DIR), interrupts_deferred():
                self._commit()
        except BaseException:
            if os.path.realpath(self._root / _CURRENT) != os.path.realpath(self._stage):
                self._discard()
            raise

    def _discard(self) -> None:
        """Remove the stage, and the kind's folder when it holds nothing committed (a failed
        first run leaves no trace that :meth:`ensure_free` would read as a result)."""
        shutil.rmtree(self._stage, ignore_errors=True)
        with _locked(self.directory / RESULTS_DIR):  # not between another writer's mkdir and mkdtemp
            if not os.path.lexists(self._root / _CURRENT):
                with contextlib.suppress(OSError):
                    self._root.rmdir()

    def write_bytes(self, name: str, data: bytes) -> None:
        with open(self._claim(name), "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())

    def savez(self, name: str, **arrays) -> None:
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        self.write_bytes(name, buffer.getvalue())

    def savefig(self, fig, name: str, **kwargs) -> None:
        buffer = io.BytesIO()
        fig.savefig(buffer, format=pathlib.Path(name).suffix.lstrip(".") or "png", **kwargs)
        self.write_bytes(name, buffer.getvalue())

    def path(self, name: str) -> pathlib.Path:
        """Where to write ``name`` for a writer that needs a file name (fsynced at the commit)."""
        return self._claim(name)

    def _claim(self, name: str) -> pathlib.Path:
        if self._stage is None:
            raise RuntimeError("ResultFiles writes only inside its `with` block")
        if pathlib.Path(name).name != name or name in (RESULTS_DIR, "", ".", ".."):
            raise ValueError(f"a result file needs a plain file name, got {name!r}")
        if name in self.names:
            raise ValueError(f"{name!r} is written twice in one result")
        self.names.append(name)
        return self._stage / name

    def _link_target(self, name: str) -> str:
        return f"{RESULTS_DIR}/{self.kind}/{_CURRENT}/{name}"

    def _is_linked(self, name: str) -> bool:
        path = self.directory / name
        return path.is_symlink() and os.readlink(path) == self._link_target(name)

    def _commit(self) -> None:
        others = [k for k in _committed_kinds(self.directory) if k != self.kind]
        if others:  # another command committed here after this one started
            raise ValueError(f"{self.directory} now holds a {others[0]} result; give another output folder")
        for name in self.names:
            if not (self._stage / name).is_file():
                raise ValueError(f"result file {name!r} was never written")
            with open(self._stage / name, "rb+") as f:
                os.fsync(f.fileno())
        _fsync_dir(self._stage)
        current = self._root / _CURRENT
        previous = sorted(os.listdir(current)) if current.is_dir() else []
        for name in self.names:
            if (self.directory / name).is_dir() and not (self.directory / name).is_symlink():
                raise ValueError(f"cannot write {self.directory / name}: it is a directory")
        try:
            stray = [n for n in self.names if os.path.lexists(self.directory / n) and not self._is_linked(n)]
            if stray:
                # Files from elsewhere (an older version) stand where links go: first make them
                # part of a committed snapshot, then turn them into links one at a time; every
                # name resolves to the same bytes throughout.
                snapshot = pathlib.Path(tempfile.mkdtemp(prefix=f"run-{os.getpid()}-", dir=self._root))
                for name in stray:  # what a reader sees now, first
                    if (self.directory / name).is_file():
                        os.link(self.directory / name, snapshot / name)
                for name in previous:
                    if not (snapshot / name).exists():
                        os.link(current / name, snapshot / name)
                _fsync_dir(snapshot)
                self._switch(snapshot)
                previous = sorted(os.listdir(snapshot))
            # Only names that resolve before and after the switch are linked before it, and the
            # previous result's names that this one lacks are unlinked first: at no instant is
            # a link visible whose file does not exist.
            for entry in self._own_links():
                if entry.name not in self.names:
                    os.unlink(entry)
            for name in self.names:
                if name in previous and not self._is_linked(name):
                    _replace_with_symlink(self.directory / name, self._link_target(name))
        except (NotImplementedError, OSError) as err:
            if not isinstance(err, NotImplementedError) and getattr(err, "errno", None) not in _NO_LINKS:
                raise
            for name in self.names:  # no symbolic or hard links here: one file at a time
                os.replace(self._stage / name, self.directory / name)
            shutil.rmtree(self._stage, ignore_errors=True)
            return
        _fsync_dir(self.directory)
        self._switch(self._stage)  # the commit
        for name in self.names:
            if not self._is_linked(name):
                _replace_with_symlink(self.directory / name, self._link_target(name))
        _fsync_dir(self.directory)
        self._clean()

    def _own_links(self) -> list[pathlib.Path]:
        prefix = f"{RESULTS_DIR}/{self.kind}/{_CURRENT}/"
        return [e for e in self.directory.iterdir() if e.is_symlink() and os.readlink(e).startswith(prefix)]

    def _clean(self) -> None:
        """Links to names the current result lacks (a kill may have left some), and the stages of
        writers that are gone; another live writer's stage is left alone."""
        for entry in self._own_links():
            if entry.name not in self.names:
                os.unlink(entry)
        for entry in os.listdir(self._root):
            path = self._root / entry
            if entry in (_CURRENT, self._stage.name):
                continue
            if path.is_symlink() or not path.is_dir():
                os.unlink(path)
            elif not _alive(entry):
                shutil.rmtree(path, ignore_errors=True)

    def _switch(self, target: pathlib.Path) -> None:
        tmp = self._root / f".{_CURRENT}-{uuid.uuid4().hex}"
        os.symlink(target.name, tmp)
        os.replace(tmp, self._root / _CURRENT)
        _fsync_dir(self._root)


def _committed_kinds(directory: pathlib.Path) -> list[str]:
    """The kinds of result committed in ``directory`` (those with a ``current`` link)."""
    root = directory / RESULTS_DIR
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if p.is_dir() and os.path.lexists(p / _CURRENT))


@contextlib.contextmanager
def _locked(root: pathlib.Path):
    """An exclusive lock on ``root`` (a lock file), so that two commits into one folder run
    one after the other and the second sees the first; no lock where locks are not offered."""
    root.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:
        yield
        return
    with open(root / ".lock", "a") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        except OSError as err:  # e.g. ENOLCK on a network file system
            import warnings

            warnings.warn(f"{root}: no lock ({err.strerror or err}); commits into this folder are not "
                          "serialized", UserWarning, 2)  # fmt: skip
            yield
            return
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def _alive(stage: str) -> bool:
    """Whether the writer whose pid names ``stage`` (``run-PID-...``) is another live process."""
    try:
        pid = int(stage.split("-")[1])
    except (IndexError, ValueError):
        return False
    return _alive_pid(pid)


def _alive_pid(pid: int) -> bool:
    """Whether ``pid`` is another live process."""
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


_NO_LINKS = {errno.EPERM, errno.EOPNOTSUPP, errno.ENOSYS, errno.EXDEV, errno.EMLINK}


def _replace_with_symlink(path: pathlib.Path, target: str) -> None:
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.link"
    os.symlink(target, tmp)
    try:
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _fsync_dir(path) -> None:
    """Make a folder's new entries durable (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as err:  # a folder that cannot be fsynced is not an error; a failing disk is
        if err.errno not in (errno.EINVAL, errno.EBADF, errno.EOPNOTSUPP, errno.ENOTSUP):
            raise
    finally:
        os.close(fd)
