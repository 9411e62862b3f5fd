"""Reports a reader can trust: computed verdicts, ties and percentages, atomic results, and
every scenario's quick run checked as written (claims table first, every verdict one of the
three, every figure passing the figure checks, no citation outside the repository).
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from conftest import REPO, isolated

from cosim import reproduce
from cosim.reporting import report
from cosim.reporting.report import (
    BENCH,
    NOT_JUDGEABLE,
    NOT_JUDGED,
    NOT_REPRODUCED,
    OPEN,
    REPRODUCED,
    REQUIREMENT,
    Claim,
    Outcome,
    atomic_folder,
    claims_section,
    ordered,
    ranking,
    reduction,
)
from cosim.scenarios import SCENARIOS, ddvc_steering, hdd_ptos, presliding_pid, tustin_ekf

VERDICTS = (REPRODUCED, NOT_REPRODUCED, NOT_JUDGEABLE, NOT_JUDGED)


# --- the claim machinery --------------------------------------------------------------------
def test_a_claim_verdict_follows_its_criterion():
    assert Claim.judged("c", "1", "1", "x <= 1", True).verdict == REPRODUCED
    assert Claim.judged("c", "1", "2", "x <= 1", False).verdict == NOT_REPRODUCED
    c = Claim.not_judged("c", "1", "x <= 1", "quick run: 1 s of 3 s")
    assert c.verdict == NOT_JUDGED and c.verdict_text().endswith("quick run: 1 s of 3 s")
    b = Claim.not_judgeable(BENCH, "c", "0.25 s", "4 ms", "within 25%", "bench", False)
    assert b.verdict == NOT_JUDGEABLE and b.klass == "not judgeable (bench)"
    assert b.verdict_text() == "not judgeable (bench): bench (criterion not met)"
    with pytest.raises(ValueError):
        Claim.not_judgeable("guess", "c", "", "", "", "")


def test_the_claims_section_counts_each_class():
    text = claims_section([Claim.judged("a", "", "", "", True),
                           Claim.judged("b", "", "", "", False),
                           Claim.not_judgeable(BENCH, "d", "", "", "", "on the bench"),
                           Claim.not_judgeable(REQUIREMENT, "e", "", "", "", "gains"),
                           Claim.not_judged("left out", "", "", "too short"),
                           Claim.judged("v", "", "", "", True, variant="bias state")],
                          "quick")
    assert text.startswith("## The paper's claims, judged")
    assert ("This quick run: 5 claims: 1 reproduced, 1 not reproduced, 2 not judgeable "
            "(bench 1, open 0, requirement 1), 1 not judged in this run.") in text
    assert "Left out in this run (reasons in the table): left out." in text
    assert ("Variant bias state: 1 claims: 1 reproduced, 0 not reproduced, 0 not judgeable "
            "(bench 0, open 0, requirement 0).") in text
    assert "| v [variant: bias state] |" in text
    assert "| claim | paper value | measured | criterion | verdict |" in text


def test_metrics_csv_carries_each_claim_class(tmp_path):
    o = Outcome("s")
    o.add("case", "m", 1.0, "s")
    o.add_claims([Claim.judged("a", "1", "1", "x", True),
                  Claim.not_judgeable(OPEN, "b", "", "", "", "lost", variant="v2")])
    report.write_metrics(tmp_path / "metrics.csv", o.rows)
    with (tmp_path / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["class"] for r in rows] == ["", REPRODUCED, "not judgeable (open)"]
    assert rows[2]["case"] == "claim, variant v2" and rows[2]["note"] == "lost"
    assert set(report.class_counts(
        [Claim.judged("a", "", "", "", True)]).values()) == {0, 1}


def test_ties_are_ties_and_nan_is_not_measured():
    assert ranking({"ARC": 0.0, "I-PD": 0.0, "none": 1.8}, 1e-4) == "ARC = I-PD < none"
    assert ranking({"a": 2.0, "b": 1.0, "c": 1.00001}, 1e-3) == "b = c < a"
    assert ranking({"a": 1.0, "b": math.nan}, 0.1) == "a (b: not measured)"
    assert not ordered({"ARC": 0.0, "I-PD": 0.0, "none": 1.8}, ("ARC", "I-PD", "none"), 1e-4)
    assert ordered({"ARC": 0.0, "I-PD": 0.5, "none": 1.8}, ("ARC", "I-PD", "none"), 1e-4)


def test_no_percentage_over_a_base_near_zero():
    assert math.isnan(reduction(3.5e-9, 2.8e-3, floor=1e-6))
    assert reduction(2.0, 1.0, floor=1e-6) == pytest.approx(50.0)
    assert math.isnan(reduction(0.0, 0.0))
    assert report.percent(math.nan) == "no percentage (base near zero)"


# --- each scenario's criteria: the paper's numbers pass, a negative control fails ----------
def _ddvc_metrics(dz: dict[str, float], friction: dict[str, float]) -> dict:
    """Step and periodic figures of merit of the three controllers: total dead zones ``dz``,
    their part caused by friction ``friction``, the rest scaled from ``dz``."""
    met: dict = {}
    for sig in ("positive step", "negative step"):
        for k, v in dz.items():
            met[(k, sig)] = {"starting dead zone": v, ddvc_steering.FRICTION_DZ: friction[k],
                             ddvc_steering.TWIN: v - friction[k],
                             "stick-slip duration": 7.24 * v, "chattering amplitude": 1e-3 * v,
                             "RMD": v}
    for sig in ("triangle", "sine"):
        for k, v in dz.items():
            met[(k, sig)] = {"flat-top durations": [v, v], "flat-top duration (sum)": 2 * v,
                             "RMD": v, "peak error": v}
    return met


FULL_DDVC = ddvc_steering.Settings(dict(ddvc_steering.SIGNALS), ())
FIRST = ("Compensation shortens the starting dead zone (positive step, Fig. 5A), on its part "
         "caused by friction")


def test_the_ddvc_verdicts_are_computed_from_the_numbers():
    """The paper's order reproduces every ordering claim and meets every bench criterion;
    a tie in friction's part fails the first (negative control)."""
    paper = {"none": 0.25, "I-PD": 0.15, "ARC": 0.072}
    claims = {c.claim: c for c in ddvc_steering._claims(
        FULL_DDVC, _ddvc_metrics(paper, paper))}
    assert claims[FIRST].verdict == REPRODUCED
    assert claims["Compensation shortens the stick-slip (positive step, Fig. 5A)"].verdict \
        == REPRODUCED
    assert [c.verdict for c in claims.values() if "Flat tops" in c.claim
            or "abstract" in c.claim] == [REPRODUCED, REPRODUCED]
    bench = claims["Starting dead zone durations (positive step)"]
    assert bench.klass == "not judgeable (bench)" and bench.holds is True
    assert claims["Stick-slip durations (positive step)"].holds is False  # ARC 0.52 s
    assert {c.kind for c in claims.values()} == {"result", "bench", "open"}
    tied = _ddvc_metrics(paper, {"none": 0.1, "I-PD": 0.05, "ARC": 0.05})
    claims = {c.claim: c for c in ddvc_steering._claims(FULL_DDVC, tied)}
    assert claims[FIRST].verdict == NOT_REPRODUCED
    assert "ARC = I-PD < none" in claims[FIRST].measured
    far = _ddvc_metrics({k: 10 * v for k, v in paper.items()}, paper)
    claims = {c.claim: c for c in ddvc_steering._claims(FULL_DDVC, far)}
    assert claims["Starting dead zone durations (positive step)"].holds is False
    assert claims["Negative step: how much I-PD and ARC reduce the stick-slip (Fig. 5B, "
                  "Table 4)"].holds is False  # 40% / 71% against the paper's 37.9 / 59.2
    chat = claims["Negative step: the chattering amplitude falls with the PID (Table 4)"]
    assert chat.holds is False  # 40% against the paper's 85.7%
    backwards = {c.claim: c for c in ddvc_steering._claims(FULL_DDVC, _ddvc_metrics(
        {"none": 0.072, "I-PD": 0.15, "ARC": 0.25}, paper))}
    assert [c.verdict for c in backwards.values() if "Flat tops" in c.claim
            or "abstract" in c.claim] == [NOT_REPRODUCED, NOT_REPRODUCED]
    quick = ddvc_steering.Settings({"positive step": 1.0, "negative step": 1.0}, ())
    claims = {c.claim: c for c in ddvc_steering._claims(quick, _ddvc_metrics(paper, paper))}
    assert claims[FIRST].verdict == REPRODUCED  # the dead zone ends within 1 s
    assert claims["Compensation shortens the stick-slip (positive step, Fig. 5A)"].verdict \
        == NOT_JUDGED


def test_the_ddvc_lost_motion_variant_has_its_own_rows_and_the_plays_dead_zone():
    """The variant's rows come from its own figures of merit (no negative step run), each
    marked with the variant; the play's own dead zone is its twin minus the rigid twin."""
    paper = {"none": 0.25, "I-PD": 0.15, "ARC": 0.072}
    rigid = _ddvc_metrics(paper, paper)
    lost = {key: dict(m) for key, m in _ddvc_metrics(
        {k: v + 0.01 for k, v in paper.items()}, {"none": 0.01, "I-PD": 0.02, "ARC": 0.03}
    ).items() if key[1] != "negative step"}
    st = FULL_DDVC.lost_motion()
    assert "negative step" not in st.signals
    rows = ddvc_steering.lost_motion_claims(st, lost)
    assert rows and {c.variant for c in rows} == {ddvc_steering.LOST}
    assert not any(c.claim.startswith("Negative step") for c in rows)
    first = {c.claim: c for c in rows}[FIRST]
    assert first.verdict == NOT_REPRODUCED  # friction's part 10 < 20 < 30 ms: the wrong order
    text = ddvc_steering.lost_motion_section(rigid, lost)
    for k in ddvc_steering.CONTROLLERS:  # twin: (v + 0.01 - f_lost) - (v - v) per controller
        f_lost = {"none": 0.01, "I-PD": 0.02, "ARC": 0.03}[k]
        assert lost[(k, "positive step")][ddvc_steering.LOST_DZ] == pytest.approx(
            paper[k] + 0.01 - f_lost)
    assert "without / with the lost motion" in text


def _hdd_outcome(comp_ideal: float = 1e-3, static: float = 1.0, share: float = 0.04,
                 worst: float | None = None) -> Outcome:
    o = Outcome("hdd_ptos")
    for comp, obs in hdd_ptos.LOOPS:
        c = hdd_ptos.case("fig7", comp, obs)
        ss = comp_ideal if (comp, obs) == (True, False) else static
        o.add(c, "steady-state |e| mean", ss)
        o.add(c, "steady-state |e| max", ss if worst is None else worst)
        if comp:
            o.add(c, "compensator share rms(i_c)/rms(i)", share)
            o.add(c, "peak-to-peak i_c after settling (chatter)", 0.02)
    return o


def test_the_hdd_verdicts_are_computed_from_the_numbers():
    def verdicts(o: Outcome) -> dict[str, Claim]:
        return {c.claim.split(" (")[0]: c for c in hdd_ptos._claims(o)}

    zero = "With the compensator the error goes to zero"
    good = hdd_ptos._claims(_hdd_outcome())
    assert [c.verdict for c in good if c.kind == "result"] == [REPRODUCED] * 5
    assert {c.claim: c for c in good}[zero + " (Fig. 7(b), §3), observer"].kind == OPEN
    assert hdd_ptos._claims(_hdd_outcome(comp_ideal=0.5))[2].verdict == NOT_REPRODUCED
    # negative controls: no static error without compensation, chatter, a diverged loop
    assert hdd_ptos._claims(_hdd_outcome(static=0.0))[0].verdict == NOT_REPRODUCED
    assert verdicts(_hdd_outcome(share=0.5))["The compensator's chatter is very small in the "
                                              "whole control output"].verdict == NOT_REPRODUCED
    e_s = hdd_ptos.E_S / hdd_ptos.TRACK
    assert verdicts(_hdd_outcome(worst=2 * e_s))["The compensated loop is stable"].verdict \
        == NOT_REPRODUCED


def test_the_hdd_variants_judge_their_own_loops_with_their_own_rows():
    """The bias-state observer variant: its rows come from its own loops' metrics (case
    names with the variant), only the rows it changes, each marked with the variant; the
    default's rows do not move when a variant's numbers do."""
    bias = hdd_ptos.VARIANTS[0]
    o = _hdd_outcome(static=0.5)  # default: compensated observer loop not at zero
    for comp in (False, True):
        c = bias.case(hdd_ptos.case("fig7", comp, True))
        o.add(c, "steady-state |e| mean", 1e-3 if comp else 0.5)
        o.add(c, "steady-state |e| max", 1e-3 if comp else 0.5)
        if comp:
            o.add(c, "compensator share rms(i_c)/rms(i)", 0.04)
            o.add(c, "peak-to-peak i_c after settling (chatter)", 0.02)
    default = hdd_ptos._claims(o)
    rows = hdd_ptos._claims(o, bias)
    assert {c.variant for c in rows} == {bias.name} and len(rows) == 4
    zero = {c.claim: c for c in rows}["With the compensator the error goes to zero "
                                       "(Fig. 7(b), §3), observer"]
    assert zero.kind == OPEN and zero.holds is True
    assert {c.claim: c for c in default}[zero.claim].holds is False
    assert all("ideal state feedback" not in c.claim for c in rows)
    # negative control: the variant's compensated loop diverges, its stability row fails
    o.add(bias.case(hdd_ptos.case("fig7", True, True)), "steady-state |e| max", 10.0)
    again = {c.claim.split(" (")[0]: c for c in hdd_ptos._claims(o, bias)}
    assert again["The compensated loop is stable"].verdict == NOT_REPRODUCED
    assert hdd_ptos._claims(o) == default


def test_the_hdd_design_condition_is_a_requirement_that_can_fail():
    paper = hdd_ptos.design_condition_claim(hdd_ptos.K1, 0.7)
    assert paper.klass == "not judgeable (requirement)" and paper.holds is False
    assert "complex" in paper.measured and "zeta = 1/sqrt(2 alpha) = 0.8452" in paper.measured
    met = hdd_ptos.design_condition_claim(hdd_ptos.K1, 0.4)  # zeta 1.118: real roots
    assert met.holds is True and "(real)" in met.measured
    for k1 in (1e2, 1e4):  # alpha alone decides
        assert hdd_ptos.design_condition(k1, 0.7)["real"] is False


def test_the_presliding_criteria_fail_on_their_negative_controls():
    t = np.arange(0.0, 200.0, 0.01)
    floor = presliding_pid.MARGIN * presliding_pid.FLOOR
    falling = 1e-6 * np.exp(-t)  # reaches the floor at about 31 s
    trend = presliding_pid.trend_before_floor(t, falling)
    assert trend["slope"] == pytest.approx(-1 / math.log(10), rel=1e-6)
    assert trend["t_floor"] == pytest.approx(math.log(1e-6 / floor), abs=0.02)
    assert presliding_pid.decreasing_before_floor(trend)
    flat = presliding_pid.trend_before_floor(t, np.full_like(t, 1e-9))  # at rest above it
    assert not presliding_pid.decreasing_before_floor(flat)
    jitter = presliding_pid.trend_before_floor(t, np.where(t < 0.55, 1e-6 * np.exp(-t),
                                                           floor / 2))
    assert jitter["samples"] < presliding_pid.MIN_SAMPLES  # floor 50 ms after the start
    assert not presliding_pid.decreasing_before_floor(jitter)
    assert presliding_pid.aperiodic_pattern(0.001, 1e-9, 5e-9)
    assert not presliding_pid.aperiodic_pattern(0.001, floor / 3, floor)  # round-off jitter
    assert not presliding_pid.aperiodic_pattern(-0.05, 1e-9, 5e-9)  # still converging
    assert not presliding_pid.aperiodic_pattern(0.001, 1e-9, 1.5e-9)  # a rest, no pattern


def _presliding_outcome(settling: tuple[float, float, float] = (0.28, 0.5, 163.0),
                        overshoot: float = 0.0, end_ratio: float = 1.0,
                        slopes: tuple[float, float, float] = (-0.01, -0.011, -0.0105),
                        trend: float = -0.3, pattern: tuple[float, float, float] = (
                            1e-3, 1e-9, 5e-9)) -> Outcome:
    """The numbers the presliding claims read, the paper's kind by default."""
    o = Outcome("presliding_pid")
    for K, ts in zip(presliding_pid.K_VALUES, settling):
        o.add(f"K={K:g}", "settling time 2% (linearised)", ts)
    o.add("root locus", "largest real part over dF/dz in [0, 1e6]", -0.02)
    for case in ("B=0 reduced", "dF/dz=0 third order"):
        o.add(case, "settling time 2%", 0.4)
        o.add(case, "overshoot", overshoot)
    o.add("Fig. 5", "max |x_reduced - x_third_order|", 0.2)
    for B, sl in zip(presliding_pid.B_VALUES, slopes):
        o.add(f"B={B:g}", "|e| at end (FMU)", 1e-4 * end_ratio)
        o.add(f"B={B:g}", "|e| at end (exact solution)", 1e-4)
        o.add(f"B={B:g}", "slope of log10|e| over 2nd half", sl)
    o.add("S=1000", "slope of log10|e| before the floor", trend)
    o.add("S=1000", "stretch above the floor", 5.0)
    o.add("S=1000", "samples above the floor", 500.0)
    o.add("S=1000", "time |e| reaches the floor", 6.0)
    for S in presliding_pid.S_VALUES[1:]:
        o.add(f"S={S:g}", "slope of log10|e| over 2nd half", pattern[0])
        o.add(f"S={S:g}", "steady-state |e| min (last 10%)", pattern[1])
        o.add(f"S={S:g}", "steady-state |e| max (last 10%)", pattern[2])
    return o


def test_the_presliding_verdicts_are_computed_from_the_numbers():
    def verdicts(**kw: Any) -> list[str]:
        claims = presliding_pid._claims(_presliding_outcome(**kw), presliding_pid.FULL)
        return [c.verdict for c in claims if c.kind == "result"]

    assert verdicts() == [REPRODUCED] * 6
    floor = presliding_pid.MARGIN * presliding_pid.FLOOR
    for kw, i in ((dict(settling=(0.28, 0.2, 163.0)), 0), (dict(overshoot=0.05), 1),
                  (dict(end_ratio=1.5), 2), (dict(slopes=(-0.01, -0.05, -0.0105)), 3),
                  (dict(trend=0.0), 4), (dict(pattern=(1e-3, floor / 3, floor)), 5)):
        v = verdicts(**kw)  # each negative control fails its row only
        assert v[i] == NOT_REPRODUCED and v.count(NOT_REPRODUCED) == 1, (kw, v)


def test_the_routh_condition_is_a_requirement_that_can_fail():
    ok = presliding_pid.routh_claim(presliding_pid.KP, presliding_pid.KI, presliding_pid.KD,
                                    -1.0)
    assert ok.klass == "not judgeable (requirement)" and ok.holds is True
    assert presliding_pid.routh_claim(1.0, 10.0, 1.0, 0.5).holds is False  # Kp < Ki/Kd


def test_the_tustin_verdicts_are_computed_from_the_numbers():
    def m(scale_wfc: float) -> dict:
        return {k: {"rmd": v[0] * (scale_wfc if k[1] == "WFC" else 1.0),
                    "pe": v[1] * (scale_wfc if k[1] == "WFC" else 1.0)}
                for k, v in tustin_ekf.PAPER_TABLES.items()}

    full = tustin_ekf.Settings()
    paper = {c.claim: c for c in tustin_ekf._claims(full, m(1.0))}
    assert paper["WFC lowers the RMD for all three signals (conclusion)"].verdict == REPRODUCED
    assert paper["WFC's change of the sine's RMD (Table 1)"].verdict == REPRODUCED
    tri = paper["WFC's change of the triangle's RMD (Table 1)"]
    assert tri.klass == "not judgeable (open)" and tri.holds is True
    worse = {c.claim: c for c in tustin_ekf._claims(full, m(10.0))}  # negative control
    assert worse["WFC lowers the RMD for all three signals (conclusion)"].verdict \
        == NOT_REPRODUCED
    assert worse["WFC's change of the sine's RMD (Table 1)"].verdict == NOT_REPRODUCED
    assert worse["The RMD of each of the six loops (Table 1, captions)"].holds is False


# --- atomic results -------------------------------------------------------------------------
def test_an_interrupted_run_leaves_the_old_results_whole(tmp_path):
    final = tmp_path / "scenario"
    final.mkdir()
    (final / "old.csv").write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_folder(final) as out:
        (out / "new.csv").write_text("new")
        raise KeyboardInterrupt
    assert sorted(p.name for p in final.iterdir()) == ["old.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["scenario"]  # nothing partial left


def test_a_completed_run_replaces_the_results_and_keeps_the_study(tmp_path):
    final = tmp_path / "scenario"
    (final / "study").mkdir(parents=True)
    (final / "study" / "study.md").write_text("study")
    (final / "old.csv").write_text("old")
    (tmp_path / ".scenario.killed.partial").mkdir()  # a killed run's leftover
    with atomic_folder(final, keep=("study",)) as out:
        (out / "new.csv").write_text("new")
    assert sorted(p.name for p in final.iterdir()) == ["new.csv", "study"]
    assert (final / "study" / "study.md").read_text() == "study"
    assert [p.name for p in tmp_path.iterdir()] == ["scenario"]


def test_the_cli_writes_a_scenario_atomically(tmp_path, monkeypatch):
    def run(out: Path, quick: bool) -> Outcome:
        (out / "report.md").write_text("new report")
        if quick:
            raise RuntimeError("killed half-way")
        o = Outcome("fake")
        o.report = out / "report.md"
        return o

    monkeypatch.setenv("COSIM_RESULTS_DIR", str(tmp_path))
    monkeypatch.setitem(SCENARIOS, "fake", SimpleNamespace(run=run))
    (tmp_path / "fake").mkdir()
    (tmp_path / "fake" / "report.md").write_text("old report")
    (tmp_path / "fake" / "figure.png").write_text("old figure")
    with pytest.raises(RuntimeError):
        reproduce.run_scenario("fake", quick=True)
    assert (tmp_path / "fake" / "report.md").read_text() == "old report"
    assert (tmp_path / "fake" / "figure.png").exists()
    outcome = reproduce.run_scenario("fake", quick=False)
    assert outcome.report == tmp_path / "fake" / "report.md"
    assert sorted(p.name for p in (tmp_path / "fake").iterdir()) == ["report.md"]


def test_every_link_of_the_results_index_resolves(tmp_path):
    names = list(SCENARIOS)
    (tmp_path / names[0] / "study").mkdir(parents=True)
    (tmp_path / names[0] / "study" / "study.md").write_text("")
    (tmp_path / names[0] / "report.md").write_text("")
    (tmp_path / "metrics.csv").write_text("")
    timings = [(f"{names[0]} study", 1.0), (names[0], 2.0), (names[1], 3.0),
               ("libcosim parity", 4.0)]
    text = "\n".join(reproduce.results_index(timings, tmp_path))
    links = re.findall(r"\]\(([^)]+)\)", text)
    assert links and all((tmp_path / link).exists() for link in links)
    assert f"{names[1]} | — |" in text and "libcosim parity | — |" in text


# --- every scenario's quick run, as written -------------------------------------------------
def _quick(name: str, out: Path) -> dict:
    seen = []
    with report.observing_figures(
            lambda path, fig: seen.append((path.name, report.figure_problems(fig)))):
        SCENARIOS[name].run(out, quick=True)
    return {"figures": seen, "report": (out / "report.md").read_text(),
            "pngs": sorted(p.name for p in out.glob("*.png")), "folder": str(out)}


@pytest.fixture(scope="module")
def quick_runs(fmu_dir, tmp_path_factory) -> dict[str, dict]:
    out = {}
    for name in SCENARIOS:
        folder = tmp_path_factory.mktemp(name)
        out[name] = isolated(_run_in_repo, name, folder)
    return out


def _run_in_repo(name: str, folder: Path) -> dict:
    import os

    os.chdir(REPO)  # the scenario systems find their FMUs in fmus/
    return _quick(name, folder)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_figure_of_the_quick_run_passes_the_checks(quick_runs, name):
    run = quick_runs[name]
    assert sorted(f for f, _ in run["figures"]) == run["pngs"]  # every figure was checked
    bad = {f: problems for f, problems in run["figures"] if problems}
    assert bad == {}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_the_quick_report_opens_with_computed_claims(quick_runs, name):
    text = quick_runs[name]["report"]
    sections = re.findall(r"^## (.+)$", text, flags=re.M)
    assert sections[0] == "The paper's claims, judged"
    table = text.split("## The paper's claims, judged", 1)[1].split("\n\n")[2]
    rows = table.splitlines()[2:]
    assert rows
    for row in rows:
        verdict = row.rstrip(" |").rsplit("| ", 1)[1]
        assert verdict.startswith(VERDICTS), row
        if verdict.startswith(NOT_JUDGED):
            assert verdict.startswith(NOT_JUDGED + ": "), row  # with its reason
    assert "shared/" not in text
    folder = Path(quick_runs[name]["folder"])
    links = re.findall(r"\]\(([^)]*docs/scenarios/[^)]+\.md)\)", text)
    assert links and all((folder / link).resolve().is_file() for link in links), links
