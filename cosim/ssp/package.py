"""Where a package's files are: an ``.ssp`` extracted into a private folder, an ``.ssd`` file
and the folder it sits in, or a folder holding ``SystemStructure.ssd``.

An ``.ssp`` is extracted member by member into a folder of its own (``mkdtemp``: unique, mode
0700), so two runs of one package never share or delete each other's files and nothing
planted in the temporary directory is followed. A member that is a symbolic link, has an
absolute name, climbs out with ``..`` or repeats another member is refused; the folder is
removed when the package is closed, at the latest at process exit, also after an error.

Every file a package names (a component's ``source``, a parameter or mapping file, a signal
dictionary) is a relative URI resolved against the file that names it and must stay inside
the package: an absolute path, a URI scheme or a path through ``..`` or a symbolic link out
of the package is a ``TopologyError`` naming the element and the file.
"""

from __future__ import annotations

import os
import shutil
import stat
import zipfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlsplit

from .. import tempdirs
from ..errors import TopologyError

DEFAULT_SSD = "SystemStructure.ssd"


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

    def __init__(self, root: Path, ssd: Path, display: str, owned: bool) -> None:
        self.root = root.resolve()
        self.ssd = ssd
        self.display = display
        self.owned = owned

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
        root, owned = tempdirs.private_dir("ssp"), True
    else:
        root, owned = Path(extract_to), False
        root.mkdir(parents=True, exist_ok=True)
    try:
        _extract(path, root)
        ssd = root / DEFAULT_SSD
        if not ssd.is_file():
            raise TopologyError(f"{path}: the package holds no {DEFAULT_SSD} at its root")
    except BaseException:
        if owned:
            _remove_private_dir(root)
        raise
    return Package(root, ssd, str(path), owned)


def _extract(archive: Path, root: Path) -> None:
    """Extract every member of ``archive`` into ``root``, refusing links and escapes."""
    try:
        with zipfile.ZipFile(archive) as zf:
            for info in zf.infolist():
                name = info.filename.replace("\\", "/")
                where = f"{archive}: member {info.filename!r}"
                mode = info.external_attr >> 16
                if info.create_system == 3 and stat.S_ISLNK(mode):
                    raise TopologyError(f"{where} is a symbolic link (refused)")
                rel = PurePosixPath(name)
                if rel.is_absolute() or (rel.parts and ":" in rel.parts[0]):
                    raise TopologyError(f"{where} has an absolute name (refused)")
                if ".." in rel.parts:
                    raise TopologyError(f"{where} climbs out of the package with '..' "
                                        f"(refused)")
                target = root.joinpath(*rel.parts) if rel.parts else root
                if name.endswith("/"):
                    target.mkdir(mode=0o700, parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
                flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
                try:
                    fd = os.open(target, flags, 0o600)
                except FileExistsError:
                    raise TopologyError(f"{where} appears twice in the archive") from None
                with os.fdopen(fd, "wb") as out, zf.open(info) as src:
                    shutil.copyfileobj(src, out)
    except zipfile.BadZipFile as exc:
        raise TopologyError(f"{archive}: damaged zip archive: {exc}") from None
    except OSError as exc:
        raise TopologyError(f"{archive}: cannot extract: {exc}") from None
