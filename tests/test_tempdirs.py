"""``cosim.tempdirs``: private folders removed on every exit path, stale ones swept.

Removed when the ``with`` block ends (an exception included), at a normal process exit, at
the ``cosim`` command's SIGTERM, by a forked child for its own folders only; a folder of a
killed process is swept by the next command that extracts (its lock is free, its process
gone), never while its owner lives, and nothing else in the temporary directory is
touched.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO

from cosim import tempdirs


def test_private_folder_is_owner_only_and_named_by_use_and_process(tmp_path):
    with tempdirs.private_tempdir("ssp", tmp_path) as d:
        assert stat.S_IMODE(d.stat().st_mode) == 0o700
        assert d.name.startswith(f"fcs_ssp_{os.getpid()}_")
        assert tempdirs.owner_pid(d) == os.getpid()
    assert not d.exists()
    with pytest.raises(ValueError):
        tempdirs.private_dir("Bad_Use", tmp_path)


def test_removed_when_the_block_raises(tmp_path):
    with pytest.raises(KeyError), tempdirs.private_tempdir("build", tmp_path) as d:
        (d / "half").write_text("x")
        raise KeyError("interrupted")
    assert not d.exists()


def test_a_forked_child_removes_its_own_folders_only(tmp_path):
    mine = tempdirs.private_dir("fmus", tmp_path)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        child = tempdirs.private_dir("fmus", tmp_path)
        os.write(w, str(child).encode())
        tempdirs.remove_own()
        os._exit(0)
    os.close(w)
    child = Path(os.read(r, 4096).decode())
    os.waitpid(pid, 0)
    assert mine.exists() and not child.exists()
    tempdirs.remove(mine)


EXIT_SCRIPT = """
import sys
from cosim import tempdirs
print(tempdirs.private_dir("fmus", sys.argv[1]), flush=True)
"""

SIGTERM_SCRIPT = """
import sys, time
from cosim import cli, tempdirs

def main():
    print(tempdirs.private_dir("fmus", sys.argv[1]), flush=True)
    time.sleep(60)
    return 0

cli.main = main
cli.entry()
"""


def test_removed_at_normal_exit(tmp_path):
    out = subprocess.run([sys.executable, "-c", EXIT_SCRIPT, str(tmp_path)], cwd=REPO,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert not Path(out.stdout.strip()).exists()


def test_removed_when_the_cosim_command_gets_sigterm(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", SIGTERM_SCRIPT, str(tmp_path)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    folder = Path(proc.stdout.readline().strip())
    assert folder.is_dir()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert not folder.exists()


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_sweep_removes_only_stale_folders_of_dead_owners(tmp_path):
    dead, now = _dead_pid(), time.time()
    old = now - 2 * tempdirs.MAX_AGE
    stale = tmp_path / f"fcs_build_{dead}_abc"
    fresh = tmp_path / f"fcs_fmus_{dead}_def"  # killed a moment ago: gone at once
    living = tmp_path / f"fcs_fmus_{os.getppid()}_ghi"
    others = [tmp_path / "fcs_ssp_0123456789abcdef", tmp_path / "fcs_fmus_k5epy8u_",
              tmp_path / "unrelated"]
    for d in [stale, fresh, living, *others]:
        d.mkdir()
        (d / "f").write_text("x")
        os.utime(d, (old, old) if d not in (fresh, living) else (now, now))
    assert sorted(tempdirs.sweep(tmp_path)) == [stale, fresh]
    assert all(d.exists() for d in [living, *others])
    # an unlocked folder of a live process id a day old: the id was reused
    assert tempdirs.sweep(tmp_path, now=now + 2 * tempdirs.MAX_AGE) == [living]


HOLDER = """
import sys, time
from cosim import tempdirs
print(tempdirs.private_dir("ssp", sys.argv[1]), flush=True)
time.sleep(60)
"""


def test_a_folder_held_by_a_live_process_is_kept_and_swept_once_it_is_killed(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path)], cwd=REPO,
                            stdout=subprocess.PIPE, text=True)
    try:
        folder = Path(proc.stdout.readline().strip())
        old = time.time() - 2 * tempdirs.MAX_AGE
        os.utime(folder, (old, old))
        assert tempdirs.locked(folder)
        assert tempdirs.sweep(tmp_path, now=time.time() + 2 * tempdirs.MAX_AGE) == []
    finally:
        proc.kill()
        proc.wait()
    assert not tempdirs.locked(folder)
    assert tempdirs.sweep(tmp_path) == [folder] and not folder.exists()
