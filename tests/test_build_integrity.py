"""The build: the pythonfmu patch, FMU verification and rebuild, no leftovers.

- The patch table matches the installed pythonfmu 0.7.0 binaries byte for byte, the patched
  code disassembles as documented, and any other library is refused with both hashes.
- Every built FMU passes ``verify_fmu``; an FMU with a corrupt member (its build hash
  intact), a wrong GUID or an unpatched binary is rebuilt by the next build and then runs.
- A build leaves no staged module on ``sys.path`` or in ``sys.modules``; what a killed
  build left (a ``.part`` file, a private temporary folder) is removed by the next one.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import pytest
import pythonfmu
from conftest import OK, isolated, open_fmu

from components.catalog import spec
from components.fmu import build_guid
from cosim import tempdirs
from cosim.build import binary_name, build_all, build_fmu, source_hash, verify_fmu
from cosim.build import pythonfmu_patch as pp

BINARIES = Path(pythonfmu.__file__).parent / "resources" / "binaries"
SHIPPED = {"linux64": BINARIES / "linux64" / "libpythonfmu-export.so",
           "win64": BINARIES / "win64" / "pythonfmu-export.dll"}
OBJDUMP = shutil.which("objdump")


# --- the patch ------------------------------------------------------------------------------
@pytest.mark.parametrize("platform", sorted(SHIPPED))
def test_patch_table_matches_the_shipped_library(platform):
    data = SHIPPED[platform].read_bytes()
    known = pp.LIBRARIES[platform]
    assert pp.sha256(data) == known.sha256
    patched = pp.patch_binary(platform, data)
    assert pp.sha256(patched) == known.patched_sha256
    changed = sum(a != b for a, b in zip(data, patched))
    assert changed == sum(sum(x != y for x, y in zip(p.original, p.patched))
                          for p in known.patches)
    assert len(patched) == len(data)


def test_patch_refuses_any_other_library():
    data = bytearray(SHIPPED["linux64"].read_bytes())
    data[100] ^= 0xFF
    with pytest.raises(pp.PatchError) as exc:
        pp.patch_binary("linux64", bytes(data))
    assert pp.sha256(bytes(data)) in str(exc.value) and pp.LINUX64.sha256 in str(exc.value)
    with pytest.raises(pp.PatchError, match="darwin64"):
        pp.patch_binary("darwin64", bytes(data))


def _disassemble(path: Path, start: int, length: int) -> list[str]:
    out = subprocess.run([OBJDUMP, "-d", "--no-show-raw-insn", str(path),
                          f"--start-address={start:#x}", f"--stop-address={start + length:#x}"],
                         capture_output=True, text=True, check=True).stdout
    return [line.split("\t", 1)[1].split()[0] for line in out.splitlines()
            if line.startswith("   ") and "\t" in line]


@pytest.mark.skipif(OBJDUMP is None, reason="objdump is not installed")
def test_patched_code_is_what_the_docs_say(tmp_path):
    data = SHIPPED["linux64"].read_bytes()
    lib = tmp_path / "patched.so"
    lib.write_bytes(pp.patch_binary("linux64", data))
    start, _ = pp.elf_symbol_offset(data, "finalizePythonInterpreter")
    assert _disassemble(lib, start, 5) == ["endbr64", "ret"]
    decref = pp.LINUX64.patches[1]
    at = pp.elf_symbol_offset(data, decref.symbol)[0] + decref.offset
    assert _disassemble(lib, at, len(decref.patched)) == ["jmp"] + ["nop"] * 22
    original = SHIPPED["linux64"]
    assert _disassemble(original, at, len(decref.original)) == [
        "mov", "mov", "test", "js", "sub", "mov", "je"]  # Py_DECREF(pGlobals)


# --- verification and rebuild ---------------------------------------------------------------
def test_every_built_fmu_is_verified_sound(fmu_dir):
    from components.catalog import CATALOG

    for s in CATALOG:
        assert verify_fmu(fmu_dir / f"{s.model_name}.fmu", s, source_hash(s)) is None


def _rewrite(path: Path, member: str, change) -> None:
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, change(data) if item.filename == member else data)
    tmp.replace(path)


def _corrupt_member_bytes(path: Path, member: str) -> None:
    """Flip a byte inside ``member``'s compressed data: the zip still opens, the CRC fails."""
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(member)
    raw = bytearray(path.read_bytes())
    header = info.header_offset
    name_len = int.from_bytes(raw[header + 26:header + 28], "little")
    extra_len = int.from_bytes(raw[header + 28:header + 30], "little")
    data_start = header + 30 + name_len + extra_len
    raw[data_start + info.compress_size // 2] ^= 0x5A
    path.write_bytes(bytes(raw))


def _runs(fmu_dir):
    with open_fmu(fmu_dir, "UnitMass", {"x0": 0.5}) as inst:
        inst.set(u=2.0)
        return inst.step(0.0, 0.01), inst.get("x", "v")


CORRUPTIONS = {
    "member CRC": lambda p, s: _corrupt_member_bytes(p, "resources/UnitMass.py"),
    "GUID": lambda p, s: _rewrite(p, "modelDescription.xml",
                                  lambda d: d.replace(build_guid("UnitMass", source_hash(s))
                                                      .encode(), b"0" * 36)),
    "unpatched binary": lambda p, s: _rewrite(p, binary_name(s, "linux64"),
                                              lambda d: SHIPPED["linux64"].read_bytes()),
}


@pytest.mark.parametrize("what", sorted(CORRUPTIONS))
def test_a_corrupt_fmu_is_rebuilt(fmu_dir, tmp_path, what):
    s = spec("UnitMass")
    dest = tmp_path / "fmus"
    dest.mkdir()
    shutil.copy2(fmu_dir / "UnitMass.fmu", dest)
    shutil.copy2(fmu_dir / "StepTranslational.fmu", dest)
    assert not build_fmu(s, dest).built  # intact: kept
    CORRUPTIONS[what](dest / "UnitMass.fmu", s)
    reason = verify_fmu(dest / "UnitMass.fmu", s, source_hash(s))
    assert reason and reason.startswith("corrupt"), reason
    result = build_fmu(s, dest)
    assert result.built and result.reason == reason
    assert verify_fmu(dest / "UnitMass.fmu", s, source_hash(s)) is None
    status, (x, v) = isolated(_runs, dest)
    assert status == OK and x == pytest.approx(0.5 + 0.5 * 2.0 * 0.01 ** 2) and v == 0.02


def test_a_build_leaves_nothing_staged_in_the_process(tmp_path):
    path, modules = list(sys.path), set(sys.modules)
    assert build_fmu(spec("UnitMass"), tmp_path, force=True).built
    assert sys.path == path
    assert not [m for m in set(sys.modules) - modules
                if m == "UnitMass" or m.startswith("fcs_")]
    assert not list(tmp_path.glob("*.part"))


KILLED_BUILD = """
import os, signal, sys
from pathlib import Path
from cosim import tempdirs
folder = tempdirs.private_dir("build")
(folder / "stage").mkdir()
Path(sys.argv[1], f"UnitMass.fmu.{os.getpid()}.part").write_bytes(b"half an FMU")
print(folder, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_what_a_killed_build_left_is_removed_by_the_next(tmp_path, monkeypatch):
    root, dest = tmp_path / "tmp", tmp_path / "fmus"
    root.mkdir()
    dest.mkdir()
    proc = subprocess.run([sys.executable, "-c", KILLED_BUILD, str(dest)],
                          env={**os.environ, "TMPDIR": str(root)}, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == -9
    folder = Path(proc.stdout.strip())
    assert folder.parent == root and folder.is_dir() and list(dest.glob("*.part"))
    monkeypatch.setattr(tempfile, "tempdir", str(root))
    alive = tempdirs.private_dir("build")  # this process's: never swept
    old = time.time() - 2 * tempdirs.MAX_AGE
    os.utime(folder, (old, old))
    os.utime(alive, (old, old))
    build_all(dest, only=["StepTranslational"])
    assert not folder.exists() and alive.exists()
    assert not list(dest.glob("*.part"))
    assert [p.name for p in dest.iterdir()] == ["StepTranslational.fmu"]
    assert not [p for p in root.iterdir() if p != alive]  # the build's own folder is gone
    tempdirs.remove(alive)
