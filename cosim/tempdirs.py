"""Private temporary folders: one helper for every folder the project unpacks or builds in.

A folder is made by ``private_dir(use)`` (or the ``private_tempdir(use)`` context manager)
in the system's temporary directory, named ``fcs_<use>_<pid>_<random>`` and readable by its
owner only (mode 0700, as ``tempfile.mkdtemp`` makes it). It is removed

- when the ``with`` block ends, however it ends (``private_tempdir``), or by ``remove``;
- at the end of the process that made it (``atexit``; a forked child removes only its own
  folders, never its parent's, and ``remove_own`` does it for a child leaving through
  ``os._exit``);
- and, when a process was killed before any of that could run (kill -9, a crash), by
  ``sweep``: a folder of ours whose owner process is gone is removed by the next build,
  run or package extraction (``cosim.build``, ``cosim.execution``, ``cosim.ssp.package``),
  whatever its age.

Uses: ``build`` (staging and packaging one FMU), ``fmus`` (the extractions a process keeps
for its lifetime), ``ssp`` (an SSP package opened for one run), ``parity`` (the libcosim
parity's packages), ``bench``. Whether the owner is gone is told by a lock: the process
that makes a folder holds an ``flock`` on it for as long as it keeps it, and the kernel lets
go of the lock when the process ends, however it ends. A folder whose lock is free and whose
owner's process id is gone is removed; one whose id was reused by an unrelated live process
after ``max_age`` (a day); one locked is kept (its owner lives, even in another process-id
namespace sharing the temporary directory). Where there is no ``flock`` (Windows) the
process id alone tells.
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

PREFIX = "fcs_"
MAX_AGE = 24 * 3600.0  # [s] a stale folder is older than this and its owner is gone
_NAME = re.compile(rf"^{PREFIX}(?P<use>[a-z0-9]+)_(?P<pid>\d+)_")
_OWN: dict[Path, int] = {}  # folder -> the process that made it
_LOCKS: dict[Path, int] = {}  # folder -> the descriptor holding its flock


def _hold(path: Path) -> None:
    """Take the folder's lock for this process (released when it ends, however)."""
    if fcntl is None:  # pragma: no cover - Windows
        return
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    _LOCKS[path] = fd


def _release(path: Path) -> None:
    fd = _LOCKS.pop(path, None)
    if fd is not None:
        os.close(fd)


def locked(path: Path) -> bool:
    """Whether a live process holds ``path``'s lock (False where there are no locks)."""
    if fcntl is None:  # pragma: no cover - Windows
        return False
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def private_dir(use: str, root: str | Path | None = None) -> Path:
    """A new private folder ``fcs_<use>_<pid>_*`` in ``root`` (default: the temp dir)."""
    if not re.fullmatch(r"[a-z0-9]+", use):
        raise ValueError(f"use {use!r}: lower-case letters and digits only")
    path = Path(tempfile.mkdtemp(prefix=f"{PREFIX}{use}_{os.getpid()}_", dir=root))
    _OWN[path] = os.getpid()
    _hold(path)
    return path


def remove(path: Path) -> None:
    """Delete a folder made by ``private_dir`` now."""
    _OWN.pop(Path(path), None)
    _release(Path(path))
    shutil.rmtree(path, ignore_errors=True)


def owned_here(path: Path) -> bool:
    """Whether this process made ``path`` with ``private_dir`` and still holds it."""
    return _OWN.get(Path(path)) == os.getpid()


@contextmanager
def private_tempdir(use: str, root: str | Path | None = None) -> Iterator[Path]:
    """``private_dir`` for the ``with`` block; removed however the block ends."""
    path = private_dir(use, root)
    try:
        yield path
    finally:
        remove(path)


def remove_own() -> None:
    """Delete every folder this process made and still holds (not a parent's, after fork)."""
    me = os.getpid()
    for path in [p for p, pid in _OWN.items() if pid == me]:
        remove(path)


atexit.register(remove_own)


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists (a process we may not signal exists too)."""
    if pid <= 0:
        return False
    if sys.platform == "win32":  # pragma: no cover - not run here
        import ctypes

        kernel32 = ctypes.windll.kernel32  # type: ignore[attr-defined]
        handle = kernel32.OpenProcess(0x1000, False, pid)  # PROCESS_QUERY_LIMITED_INFORMATION
        if not handle:
            return False
        code = ctypes.c_ulong()
        kernel32.GetExitCodeProcess(handle, ctypes.byref(code))
        kernel32.CloseHandle(handle)
        return code.value == 259  # STILL_ACTIVE
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def owner_pid(path: Path) -> int | None:
    """The process id in a ``fcs_<use>_<pid>_*`` name (None for another name)."""
    m = _NAME.match(Path(path).name)
    return int(m["pid"]) if m else None


def sweep(root: str | Path | None = None, max_age: float = MAX_AGE,
          now: float | None = None) -> list[Path]:
    """Remove stale folders of ours in ``root``: unlocked and the owner gone (its process
    id unused, or the folder older than ``max_age``: the id reused).

    Only folders named by ``private_dir`` and owned by this user are candidates; the list of
    removed folders is returned.
    """
    root = Path(root if root is not None else tempfile.gettempdir())
    now = time.time() if now is None else now
    removed: list[Path] = []
    try:
        entries = list(os.scandir(root))
    except OSError:
        return removed
    for entry in entries:
        pid = owner_pid(Path(entry.name))
        if pid is None or pid == os.getpid():
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if not entry.is_dir(follow_symlinks=False):
                continue
        except OSError:
            continue
        if hasattr(os, "getuid") and st.st_uid != os.getuid():
            continue
        if not locked(Path(entry.path)) and (
                not pid_alive(pid) or (fcntl is not None and now - st.st_mtime > max_age)):
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(Path(entry.path))
    return removed
