"""Where a package's files are: an ``.ssp`` extracted into a private folder, an ``.ssd`` file
and the folder it sits in, or a folder holding ``SystemStructure.ssd``.

An ``.ssp`` is extracted into a folder of its own (``mkdtemp``: unique, mode 0700), so two
runs of one package never share or delete each other's files and nothing planted in the
temporary directory is followed. Only the members the package uses are written, each when
the package names it (the SSD, then every ``source``): a member nothing refers to is never
extracted. What is written is capped: at most ``CAP_RATIO`` (100) times the bytes those
members take in the archive, at least ``CAP_FLOOR`` (64 MiB); a member beyond it, or one
holding more than its header says, is a ``TopologyError`` (exit 2) before its bytes are
written. A member that is a symbolic link, has an absolute name, climbs out with ``..`` or
repeats another member refuses the whole package at opening; the folder is removed when
the package is closed, at the latest at process exit, also after an error, and the folders
of processes killed before that by the next extraction (``cosim.tempdirs.sweep``).

Every file a package names (a component's ``source``, a parameter or mapping file, a signal
dictionary) is a relative URI resolved against the file that names it and must stay inside
the package: an absolute path, a URI scheme or a path through ``..`` or a symbolic link out
of the package is a ``TopologyError`` naming the element and the file.
"""

from __future__ import annotations

import os
import stat
import zipfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlsplit

from .. import tempdirs
from ..errors import TopologyError

DEFAULT_SSD = "SystemStructure.ssd"
CAP_RATIO = 100  # an extraction writes at most this many times its members' archive bytes
CAP_FLOOR = 64 << 20  # [bytes] ... and is always allowed this much


def _remove_private_dir(path: Path) -> None:
    """Remove an extraction this process made (a forked child never removes its parent's)."""
    if tempdirs.owned_here(path):
        tempdirs.remove(path)


class Package:
    """An opened SSP: its root folder, the SSD to read, and how to name its files.

    ``display`` names the package in messages (the ``.ssp`` path, or the folder); a file of
    the package is shown as ``<display>/<member>``. ``close()`` removes the extraction
    folder if this package made it.
    """

    def __init__(self, root: Path, ssd: Path, display: str, owned: bool,
                 archive: Archive | None = None) -> None:
        self.root = root.resolve()
        self.ssd = ssd
        self.display = display
        self.owned = owned
        self.archive = archive

    def name(self, path: Path) -> str:
        """``path`` (inside the package) as shown in messages."""
        try:
            rel = Path(path).resolve().relative_to(self.root).as_posix()
        except ValueError:
            return str(path)
        return f"{self.display}/{rel}"

    def shown(self, text: str) -> str:
        """``text`` (a message) with every path into the package's folder written as
        ``<display>/<member>``: an extraction folder is gone once the run ends, the member
        is what the user can find."""
        return text.replace(f"{self.root}{os.sep}", f"{self.display}/")

    def resolve(self, uri: str, base: Path, where: str) -> Path:
        """The file that the relative URI ``uri`` (written in file ``base``) names.

        ``where`` prefixes the error: the element and file that wrote the URI.
        """
        parts = urlsplit(uri)
        if parts.scheme or parts.netloc or parts.query:
            raise TopologyError(f"{where}: source {uri!r} is not a relative URI inside the "
                                f"package (absolute URIs are refused)")
        if parts.fragment:
            raise TopologyError(f"{where}: source {uri!r} has a fragment '#{parts.fragment}' "
                                f"(a reference into another document is not supported)")
        text = unquote(parts.path)
        rel = PurePosixPath(text)
        if not text or rel.is_absolute() or text.startswith("\\") or ":" in rel.parts[0]:
            raise TopologyError(f"{where}: source {uri!r} is an absolute path; a package "
                                f"refers to its files by relative URIs")
        if ".." in rel.parts:
            raise TopologyError(f"{where}: source {uri!r} leaves its folder with '..' "
                                f"(refused: the package must hold its own files)")
        path = (Path(base).parent / Path(*rel.parts)).resolve()
        if not path.is_relative_to(self.root):
            raise TopologyError(f"{where}: source {uri!r} resolves outside the package "
                                f"(through a symbolic link): refused")
        if self.archive is not None:  # an .ssp: the member is extracted now
            self.archive.extract(path.relative_to(self.root).as_posix())
        if not path.is_file():
            raise TopologyError(f"{where}: source {uri!r}: no such file in the package")
        return path

    def close(self) -> None:
        if self.owned:
            _remove_private_dir(self.root)

    def __enter__(self) -> Package:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_package(path: str | os.PathLike[str], extract_to: str | os.PathLike[str] | None = None
                 ) -> Package:
    """Open ``path``: an ``.ssp`` (a zip archive, extracted), an ``.ssd`` file, or a folder
    with ``SystemStructure.ssd``. ``extract_to`` (an empty or new folder the caller owns)
    replaces the private folder for an ``.ssp``."""
    path = Path(path)
    if path.is_dir():
        ssd = path / DEFAULT_SSD
        if not ssd.is_file():
            raise TopologyError(f"{path}: a folder package must hold {DEFAULT_SSD}")
        return Package(path, ssd, str(path), owned=False)
    if not path.is_file():
        raise TopologyError(f"{path}: no such SSP package, SSD file or folder")
    if path.suffix.lower() == ".ssd":
        return Package(path.parent, path, str(path.parent), owned=False)
    if not zipfile.is_zipfile(path):
        raise TopologyError(f"{path}: not an SSP package (an .ssp is a zip archive), an .ssd "
                            f"file or a folder")
    if extract_to is None:
        tempdirs.sweep()  # the extractions of processes killed before they could clean up
        root, owned = tempdirs.private_dir("ssp"), True
    else:
        root, owned = Path(extract_to), False
        root.mkdir(parents=True, exist_ok=True)
    try:
        archive = Archive(path, root)
        if not archive.extract(DEFAULT_SSD):
            raise TopologyError(f"{path}: the package holds no {DEFAULT_SSD} at its root")
    except BaseException:
        if owned:
            _remove_private_dir(root)
        raise
    return Package(root, root / DEFAULT_SSD, str(path), owned, archive)


class Archive:
    """The members of an ``.ssp`` (names checked at opening: no links, absolute names,
    ``..`` or repeats), extracted into ``root`` one by one as the package names them
    (``extract``), within the size cap (``CAP_RATIO``, ``CAP_FLOOR``)."""

    def __init__(self, path: Path, root: Path) -> None:
        self.path, self.root = path, root
        self.members: dict[str, zipfile.ZipInfo] = {}
        self.extracted: set[str] = set()
        self.size = self.compressed = 0  # of the members extracted so far
        try:
            with zipfile.ZipFile(path) as zf:
                infos = zf.infolist()
        except zipfile.BadZipFile as exc:
            raise TopologyError(f"{path}: damaged zip archive: {exc}") from None
        for info in infos:
            name = info.filename.replace("\\", "/")
            where = f"{path}: member {info.filename!r}"
            mode = info.external_attr >> 16
            if info.create_system == 3 and stat.S_ISLNK(mode):
                raise TopologyError(f"{where} is a symbolic link (refused)")
            rel = PurePosixPath(name)
            if rel.is_absolute() or (rel.parts and ":" in rel.parts[0]):
                raise TopologyError(f"{where} has an absolute name (refused)")
            if ".." in rel.parts:
                raise TopologyError(f"{where} climbs out of the package with '..' (refused)")
            if name.endswith("/") or not rel.parts:
                continue
            key = rel.as_posix()
            if key in self.members:
                raise TopologyError(f"{where} appears twice in the archive")
            self.members[key] = info

    def cap(self, compressed: int) -> int:
        """The most the members extracted so far plus one of ``compressed`` bytes may
        write (``CAP_RATIO`` times their bytes in the archive, at least ``CAP_FLOOR``)."""
        return max(CAP_FLOOR, CAP_RATIO * (self.compressed + compressed))

    def extract(self, member: str) -> bool:
        """Write ``member`` (a posix name) into ``root`` unless done; False if the archive
        has no such member. A member that would take the extraction beyond the cap, or
        that holds more than its header says, is refused (a zip bomb is never written)."""
        if member in self.extracted:
            return True
        info = self.members.get(member)
        if info is None:
            return False
        where = f"{self.path}: member {info.filename!r}"
        cap = self.cap(info.compress_size)
        if self.size + info.file_size > cap:
            raise TopologyError(
                f"{where} would extract to {info.file_size} bytes ({self.size} extracted "
                f"before it): beyond the cap of {cap} bytes ({CAP_RATIO} times what the "
                f"members used take in the archive, at least {CAP_FLOOR >> 20} MiB): "
                f"refused")
        target = self.root.joinpath(*PurePosixPath(member).parts)
        try:
            target.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
            flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
            fd = os.open(target, flags, 0o600)
            with os.fdopen(fd, "wb") as out, zipfile.ZipFile(self.path) as zf, \
                    zf.open(info) as src:
                written = 0
                while chunk := src.read(1 << 20):
                    written += len(chunk)
                    if written > info.file_size:
                        raise TopologyError(f"{where} holds more than the {info.file_size} "
                                            f"bytes its header says: refused")
                    out.write(chunk)
        except zipfile.BadZipFile as exc:
            raise TopologyError(f"{self.path}: damaged zip archive: {exc}") from None
        except OSError as exc:
            raise TopologyError(f"{self.path}: cannot extract {info.filename!r}: {exc}"
                                ) from None
        self.extracted.add(member)
        self.size += info.file_size
        self.compressed += info.compress_size
        return True
