"""Paper scenarios: each module has NAME, TITLE and ``run(out_dir, quick) -> Outcome``."""

from __future__ import annotations

from types import ModuleType

from . import presliding_pid

SCENARIOS: dict[str, ModuleType] = {m.NAME: m for m in (presliding_pid,)}
