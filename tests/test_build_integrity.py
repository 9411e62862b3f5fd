"""The build: the pythonfmu patch.

- The patch table matches the installed pythonfmu 0.7.0 binaries byte for byte, the patched
  code disassembles as documented, and any other library is refused with both hashes.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
import pythonfmu

from cosim import pythonfmu_patch as pp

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
