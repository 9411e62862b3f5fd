"""Result files that are whole or absent: written to a temporary name, renamed into place.

``replacing(path)`` yields a hidden temporary path in the target's own folder
(``.NAME.<pid>.<random>.partial``); when the block completes the file is flushed to disk
and renamed over the target in one step (``os.replace``), so a reader, a kill -9 or a full
disk never leaves a truncated file under the target name: it holds the old file or the
whole new one. On any exception (Ctrl-C included) the temporary file is removed and the
target is left as it was. A temporary file left by a process that no longer exists (killed
before it could clean up) is removed by the next write of the same target.

Every result writer uses it: ``Result.to_csv`` / ``to_parquet``, the figures
(``cosim.report.save``, the sweep plots), the reports, metrics and summaries.
"""

from __future__ import annotations

import os
import re
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from .tempdirs import pid_alive

_TEMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[0-9a-f]{8}\.partial$")


def temporary_name(path: Path) -> Path:
    """A fresh hidden name beside ``path`` that says whose it is (``.NAME.<pid>.<hex>.partial``)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.partial")


def remove_stale(path: Path) -> list[Path]:
    """Remove the temporary files of ``path`` left by processes that no longer exist."""
    removed: list[Path] = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        m = _TEMP.match(entry.name)
        if m and m["name"] == path.name and not pid_alive(int(m["pid"])):
            try:
                os.unlink(entry.path)
            except OSError:
                continue
            removed.append(Path(entry.path))
    return removed


def _sync(path: Path) -> None:
    """Flush ``path``'s data to disk, so the rename never publishes a file still in flight."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A temporary path to write; renamed over ``path`` when the block completes, removed
    if it raises (the folder is made if missing)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        _sync(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def open_replacing(path: str | Path, newline: str | None = "") -> Iterator[IO[str]]:
    """A text file open for writing that replaces ``path`` whole when the block completes."""
    with replacing(path) as tmp, tmp.open("w", newline=newline, encoding="utf-8") as f:
        yield f


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` whole (through ``replacing``)."""
    path = Path(path)
    with open_replacing(path, newline=None) as f:
        f.write(text)
    return path
