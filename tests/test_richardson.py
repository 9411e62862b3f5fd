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


def _series(h0, stop, values):
    """Results at h0, h0/2, h0/4 of y(t) = values(t, h) (constructed, no simulation)."""
    from cosim.recorder import Result

    out = []
    for j in range(3):
        h = h0 / 2**j
        t = np.arange(round(stop / h) + 1) * h
        out.append(Result(t, values(t, h)[:, None], ["y"], ["m"]))
    return out


def test_a_first_order_error_gives_a_reliable_estimate_of_the_true_error():
    """y_h = sin t + h cos t: error h cos t, max h; the estimate recovers it."""
    est = richardson(_series(0.01, 1.0, lambda t, h: np.sin(t) + h * np.cos(t)), "y")
    assert est["reliable"] and est["why"] == ""
    assert abs(est["order"] - 1.0) < 1e-9
    assert est["max_abs"] == pytest.approx(0.01, rel=1e-9)


def test_differences_that_do_not_shrink_label_the_estimate_unreliable():
    """y_h = sin t + 1e-3 (-1)^j: differences of 2e-3 at every halving (order 0)."""
    flip = {0.01: 1.0, 0.005: -1.0, 0.0025: 1.0}
    est = richardson(_series(0.01, 1.0, lambda t, h: np.sin(t) + 1e-3 * flip[h]
                             + 0 * t), "y")
    assert not est["reliable"] and "do not shrink" in est["why"]
    assert est["order"] == pytest.approx(0.0, abs=1e-9)


def test_an_error_held_fixed_across_h_is_invisible_to_step_halving_and_flagged():
    """y_h = sin t + c + h cos t: the differences converge (order 1, estimate h), but the
    true error c + h does not shrink below c: with the error's order the estimate is
    labelled unreliable."""
    from cosim.richardson import converging

    c = 5e-2
    est = richardson(_series(0.01, 1.0, lambda t, h: np.sin(t) + c + h * np.cos(t)), "y")
    assert est["reliable"] and est["max_abs"] == pytest.approx(0.01, rel=1e-9)  # misses c
    h = np.array([0.005, 0.0025])
    error_order = float(np.polyfit(np.log(h), np.log(c + h), 1)[0])
    ok, why = converging(est["order"], error_order)
    assert error_order < 0.5 and not ok and "held fixed" in why
    assert converging(est["order"], 1.0) == (True, "")


def test_the_study_labels_the_delayed_modes_estimate_unreliable():
    """A CaseResult with a delayed-mode error fixed across h (the DDVC study's shape: 4.85e-6
    at every h) and a converging Jacobi error: only the delayed estimates are unreliable, and
    the study's text says what is held fixed."""
    from cosim.study import CaseResult, StudyCase, held_fixed_reading, markdown

    case = StudyCase("c", "presliding", "mass.x", 0.1, True, "constructed")
    res = CaseResult(case, [1e-4, 5e-5, 2.5e-5])
    for key, errs, est in (("jacobi", [4e-7, 2e-7, 1e-7], 4e-7),
                           ("delayed", [4.853e-6, 4.852e-6, 4.851e-6], 7e-7)):
        for j, e in enumerate(errs):
            res.rows.append({"algorithm": key, "h": res.steps[j], "error": e, "wall_s": 0.0,
                             "fmu_steps": 1, "iterations": 0, "note": "",
                             "richardson": est if j == 0 else float("nan"),
                             "richardson_order": 0.98 if j == 0 else float("nan")})
    assert res.reliability("jacobi")[0] == (True, "")
    ok, why = res.reliability("delayed")[0]
    assert not ok and "held fixed" in why
    text = held_fixed_reading(res)
    assert "delayed" in text and "Jacobi" not in text and "6.9x below" in text
    assert "(unreliable)" in markdown([res], "h0") and markdown([res], "h0").count(
        "(unreliable)") == 1
