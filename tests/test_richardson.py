"""Coupling error without a monolithic reference: the Richardson estimate (step halving).

Checked where the exact coupling error is known, the project's own loops with their
monolithic reference (the estimate must be within a factor 2 of it), and on a loop with an
FMU from another tool (the C mass, which no kernel here describes): there the estimate is
the only one, it is labelled as such, and since the C mass steps bitwise like the project's
mass it must equal the estimate of the project's own loop.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from c_fmu.build import build_c_fmu, unavailable_reason
from conftest import in_dir, isolated
from test_foreign_plant import presliding_with_c_mass
from test_master_algorithms import oscillator

from cosim.accuracy.reference import MonolithicReference, coupling_error, missing_kernels
from cosim.accuracy.richardson import (
    METHOD_REFERENCE,
    METHOD_RICHARDSON,
    estimate_coupling_error,
    held_at,
    richardson,
)
from cosim.engine.master import simulate
from cosim.errors import NoReferenceError
from cosim.topologies.presliding import presliding_loop


def _both(system, stop, h, output, **options):
    held = held_at(system, h)
    runs = [simulate(held, stop, h / 2**j, record=[output], **options) for j in range(3)]
    ref = MonolithicReference(held).run(stop, h)
    return richardson(runs, output), coupling_error(runs[0], ref, output)


@pytest.mark.parametrize("case", ["oscillator", "presliding"])
@pytest.mark.parametrize("extrapolation", [0, 1])
def test_the_estimate_is_within_a_factor_two_of_the_reference_error(fmu_dir, case,
                                                                    extrapolation):
    system, stop, h, out = {
        "oscillator": (oscillator(fmu_dir), 1.0, 1 / 100, "mass.x"),
        "presliding": (in_dir(presliding_loop(S=1e3), fmu_dir), 0.3, 1e-3, "mass.x"),
    }[case]
    est, true = isolated(_both, system, stop, h, out, extrapolation=extrapolation)
    assert 0.5 <= est["max_abs"] / true["max_abs"] <= 2.0, (est, true)
    assert abs(est["order"] - (1 + extrapolation)) < 0.15  # the coupling's order shows
    assert est["method"] == METHOD_RICHARDSON


@pytest.mark.skipif(unavailable_reason() is not None, reason=str(unavailable_reason()))
def test_a_loop_with_a_foreign_fmu_gets_the_richardson_estimate(fmu_dir, tmp_path):
    mass = build_c_fmu("Mass", tmp_path, ("cs",))
    foreign = presliding_with_c_mass(fmu_dir, mass)
    own = in_dir(presliding_loop(S=1e3), fmu_dir)
    assert missing_kernels(foreign) == ["mass"] and missing_kernels(own) == []
    with pytest.raises(NoReferenceError, match="'mass'"):
        MonolithicReference(foreign)
    theirs = isolated(estimate_coupling_error, foreign, 0.3, 1e-3, "mass.s")
    ours = isolated(estimate_coupling_error, own, 0.3, 1e-3, "mass.x")
    assert theirs["method"] == METHOD_RICHARDSON and ours["method"] == METHOD_REFERENCE
    assert 0.5 <= theirs["max_abs"] / ours["max_abs"] <= 2.0, (theirs, ours)
    assert np.isclose(theirs["order"], 1.0, atol=0.1)


def test_a_foreign_fmu_named_like_a_catalog_fmu_gets_no_kernel(fmu_dir, tmp_path):
    """The file name does not decide: an FMU not built here has no kernel here."""
    from test_any_fmu import rewritten

    fake = rewritten(fmu_dir, "UnitMass", tmp_path / "UnitMass.fmu",
                     lambda xml: xml.replace("frictioncosim build on ", ""))
    system = in_dir(presliding_loop(S=1e3), fmu_dir).replace_instance("mass", fmu=str(fake))
    assert missing_kernels(system) == ["mass"]
    assert Path(fake).stem == "UnitMass"
