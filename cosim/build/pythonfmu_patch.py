"""Post-build patch of pythonfmu 0.7.0's export library (the binary every FMU carries).

pythonfmu stays the authoring tool and stays pinned, and the project carries none of its
code: what ``cosim build`` changes is a few bytes of the prebuilt library it copied into the
FMU, at offsets fixed by the library's SHA-256. The patch is applied only to the exact
library pythonfmu 0.7.0 ships; any other library is refused with a message naming both
hashes (a new pythonfmu release needs its own analysis). Each byte change is documented
below, with the source line it neutralizes; ``docs/pythonfmu_defects.md`` is the full
report (what, where, evidence, fix).

linux64 (``libpythonfmu-export.so``, GCC, x86-64):

1. ``finalizePythonInterpreter`` returns at once. The library's destructor
   ``onLibraryUnload`` (``.fini_array``) calls it after ``exit()`` (or ``dlclose``) has
   already run the ``__cxa_atexit`` destructor of the namespace-scope
   ``static std::shared_ptr<PyState> pyState``; its ``pyState = nullptr`` then releases the
   freed control block a second time (a write into freed heap memory at every exit, an
   abort when the allocator notices). The atexit destructor alone releases the state once,
   as intended.
2. In ``findClass`` (inlined into the ``PySlaveInstance`` constructor's lambda) the
   ``Py_DECREF(pGlobals)`` of a borrowed reference (``PyModule_GetDict``) is jumped over:
   without it each ``fmi2Instantiate`` took one reference from the script module's globals.

win64 (``pythonfmu-export.dll``, MSVC) is left as shipped: its ``DllMain`` sits in an
anonymous namespace, so the CRT never calls it and the exit path runs the ``pyState``
destructor once (no use after free); the borrowed-reference release is still there, and
``components.fmu`` compensates for it on Windows (``_GLOBALS_ANCHOR``). Not run here.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass

from ..errors import CosimError

PYTHONFMU_VERSION = "0.7.0"


class PatchError(CosimError):
    """The export library is not the one this patch was made for, or is malformed."""


@dataclass(frozen=True)
class Patch:
    """Bytes ``original`` at ``offset`` from the exported ``symbol`` become ``patched``."""

    symbol: str
    offset: int
    original: bytes
    patched: bytes
    why: str


@dataclass(frozen=True)
class KnownLibrary:
    """A pythonfmu export library this module knows, before and after its patches."""

    platform: str  # the FMU's binaries/<platform> folder
    sha256: str  # as shipped in pythonfmu's wheel/sdist
    patched_sha256: str  # after ``patches`` (equal to sha256 when there are none)
    patches: tuple[Patch, ...]


# The constructor lambda of PySlaveInstance (findClass is inlined into it).
CTOR_LAMBDA = "_ZZN15PySlaveInstanceC4EN9pythonfmu8fmu_dataEENKUl16PyGILState_STATEE_clES2_"

LINUX64 = KnownLibrary(
    platform="linux64",
    sha256="4be156a552c16f30eb4395805c59855d8d4086056d0f165442565f6c5fbac0c9",
    patched_sha256="ea1674c6cd77a79f059b8ebda730c509cdeeccc5c7eaef5a68ca68bb72fd7f30",
    patches=(
        Patch(
            symbol="finalizePythonInterpreter",
            # after endbr64 (kept for CET): `push %rbp` -> `ret`
            offset=4,
            original=bytes.fromhex("55"),
            patched=bytes.fromhex("c3"),
            why="PySlaveInstance.cpp:693-696 `pyState = nullptr` runs from onLibraryUnload "
                "(722-725) after exit() destroyed the static shared_ptr (667): return at once",
        ),
        Patch(
            symbol=CTOR_LAMBDA,
            # `mov -0x758(%rbp),%rcx; mov (%rcx),%eax; test; js; sub $1; mov; je _Py_Dealloc`
            # (24 bytes, Py_DECREF of pGlobals) -> `jmp +0x16` and 22 bytes of nop
            offset=0x1153,
            original=bytes.fromhex(
                "488b8da8f8ffff" "8b01" "85c0" "780b" "83e801" "8901" "0f8495020000"),
            patched=bytes.fromhex("eb16") + bytes.fromhex("90") * 22,
            why="PySlaveInstance.cpp:116 `Py_DECREF(pGlobals)` releases the borrowed result "
                "of PyModule_GetDict (57): skip it",
        ),
    ),
)

WIN64 = KnownLibrary(
    platform="win64",
    sha256="24de3fd7a3a18eae5e9106f42924a146eeed7ae7234a6d34f6f5fdae62e65a6e",
    patched_sha256="24de3fd7a3a18eae5e9106f42924a146eeed7ae7234a6d34f6f5fdae62e65a6e",
    patches=(),
)


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def elf_symbol_offset(data: bytes, name: str) -> tuple[int, int]:
    """File offset and size of the dynamic symbol ``name`` in an ELF64 little-endian image."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise PatchError("not an ELF64 little-endian library")
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]
    for sh in sections:
        if sh[1] != 11:  # SHT_DYNSYM
            continue
        _, _, _, _, sym_off, sym_size, strtab_index, _, _, entsize = sh
        str_off = sections[strtab_index][4]
        for k in range(sym_size // entsize):
            st_name, _, _, st_shndx, st_value, st_size = struct.unpack_from(
                "<IBBHQQ", data, sym_off + k * entsize)
            end = data.index(b"\0", str_off + st_name)
            if data[str_off + st_name:end].decode() != name or st_shndx == 0:
                continue
            section = sections[st_shndx]
            return st_value - section[3] + section[4], st_size
    raise PatchError(f"no dynamic symbol {name!r}")


def apply(known: KnownLibrary, data: bytes) -> bytes:
    """``data`` with ``known``'s patches; PatchError unless ``data`` is that very library."""
    found = sha256(data)
    if found != known.sha256:
        raise PatchError(
            f"pythonfmu export library for {known.platform} has SHA-256 {found}, not "
            f"{known.sha256} (pythonfmu {PYTHONFMU_VERSION} as pinned): the post-build patch "
            f"(cosim/build/pythonfmu_patch.py, docs/pythonfmu_defects.md) is made for that exact "
            f"binary only; install pythonfmu=={PYTHONFMU_VERSION}")
    out = bytearray(data)
    for p in known.patches:
        start, size = elf_symbol_offset(data, p.symbol)
        at = start + p.offset
        if p.offset + len(p.original) > size or bytes(out[at:at + len(p.original)]) != p.original:
            raise PatchError(f"{known.platform}: {p.symbol}+{p.offset:#x} does not hold the "
                             f"expected bytes {p.original.hex()}")
        if len(p.patched) != len(p.original):
            raise PatchError(f"{p.symbol}+{p.offset:#x}: a patch must keep the length")
        out[at:at + len(p.patched)] = p.patched
    return bytes(out)


LIBRARIES = {k.platform: k for k in (LINUX64, WIN64)}


def patch_binary(platform: str, data: bytes) -> bytes:
    """The FMU's binary for ``platform`` as the build writes it (patched where known)."""
    known = LIBRARIES.get(platform)
    if known is None:
        raise PatchError(f"no known pythonfmu {PYTHONFMU_VERSION} library for {platform!r}")
    return apply(known, data)
