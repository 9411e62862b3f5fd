"""Topologies as data: which instances, with which parameters, feed which.

``TOPOLOGIES`` names every scenario loop that can be exported (``cosim export-ssp NAME``):
``presliding`` (S = 1e3 1/m) and ``presliding_S<S>``, ``presliding_reduced``,
``tustin_<sine|triangle|square>_<nfc|wfc>`` and
``hdd_<fig6|fig7>_<ptos|comp>_<observer|ideal>`` and, when the steering-gear scenario is
present, ``ddvc_<none|ipd|arc>_<step|sine>``. Each entry gives the system factory, the
communication step and the scenario's horizon.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from ..engine.system import System
from ..errors import UnknownNameError


@dataclass(frozen=True)
class Topology:
    """A named loop: ``build()`` returns its System; ``step`` and ``stop`` in s."""

    name: str
    build: Callable[[], System]
    step: float
    stop: float
    scenario: str


def _registry() -> dict[str, Topology]:
    from . import hdd, presliding, tustin

    reg: dict[str, Topology] = {}

    def add(name: str, build: Callable[[], System], step: float, stop: float,
            scenario: str) -> None:
        reg[name] = Topology(name, build, step, stop, scenario)

    add("presliding", partial(presliding.presliding_loop, 1e3), 1e-3, 5.0, "presliding_pid")
    for s in (1e2, 1e3, 1e4):
        add(f"presliding_S{s:g}", partial(presliding.presliding_loop, s), 1e-3, 5.0,
            "presliding_pid")
    add("presliding_reduced", partial(presliding.reduced_loop, 0.0), 1e-3, 5.0,
        "presliding_pid")
    for signal in tustin.WAVEFORMS:
        for case, comp in (("nfc", False), ("wfc", True)):
            add(f"tustin_{signal}_{case}", partial(tustin.shaft_loop, signal, comp),
                tustin.STEP, 20.0, "tustin_ekf")
    for profile in hdd.PROFILES:
        for ctrl, comp in (("ptos", False), ("comp", True)):
            for feedback, obs in (("observer", True), ("ideal", False)):
                add(f"hdd_{profile}_{ctrl}_{feedback}", partial(hdd.hdd_loop, profile, comp, obs),
                    hdd.STEP, hdd.horizon(profile), "hdd_ptos")
    _add_ddvc(add)
    return reg


def _add_ddvc(add: Callable[..., None]) -> None:
    """The steering-gear loops (issue 5), if that scenario's topology module is present.

    Registered as ``ddvc_<none|ipd|arc>_<step|sine>``; skipped silently while that module is
    absent or does not import (it is developed in parallel)."""
    try:
        from . import ddvc
    except Exception:  # noqa: BLE001 - a module under development must not break the registry
        return
    if not hasattr(ddvc, "ddvc_loop"):
        return
    for tag, kind in (("none", "none"), ("ipd", "I-PD"), ("arc", "ARC")):
        for stag, signal in (("step", "positive step"), ("sine", "sine")):
            add(f"ddvc_{tag}_{stag}", partial(ddvc.ddvc_loop, kind, signal),
                getattr(ddvc, "STEP", 1e-4), 1.5, "ddvc_steering")


TOPOLOGIES: dict[str, Topology] = _registry()


def topology(name: str) -> Topology:
    """The registered topology ``name`` (KeyError listing the known names otherwise)."""
    try:
        return TOPOLOGIES[name]
    except KeyError:
        raise UnknownNameError(f"unknown topology {name!r}; have {sorted(TOPOLOGIES)}") from None
