"""The catalog's record type."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: ``adapter`` is ``"module:Class"`` under ``components``; ``domain`` picks units."""

    model_name: str
    adapter: str
    domain: str = ""
