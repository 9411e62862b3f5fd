"""Reports a reader can trust: computed verdicts, ties and percentages, atomic results, and
every scenario's quick run checked as written (claims table first, every verdict one of the
three, every figure passing the figure checks, no citation outside the repository).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from types import SimpleNamespace

import pytest
from conftest import REPO, isolated

from cosim import cli, report
from cosim.report import (
    NOT_JUDGED,
    NOT_REPRODUCED,
    REPRODUCED,
    Claim,
    Outcome,
    atomic_folder,
    claims_section,
    ordered,
    ranking,
    reduction,
)
from cosim.scenarios import SCENARIOS, ddvc_steering, hdd_ptos

VERDICTS = (REPRODUCED, NOT_REPRODUCED, NOT_JUDGED)


# --- the claim machinery --------------------------------------------------------------------
def test_a_claim_verdict_follows_its_criterion():
    assert Claim.judged("c", "1", "1", "x <= 1", True).verdict == REPRODUCED
    assert Claim.judged("c", "1", "2", "x <= 1", False).verdict == NOT_REPRODUCED
    c = Claim.not_judged("c", "1", "x <= 1", "quick run: 1 s of 3 s")
    assert c.verdict == NOT_JUDGED and c.verdict_text().endswith("quick run: 1 s of 3 s")


def test_the_claims_section_counts_what_it_shows():
    text = claims_section([Claim.judged("a", "", "", "", True),
                           Claim.judged("b", "", "", "", False),
                           Claim.not_judged("left out", "", "", "too short")], "quick")
    assert text.startswith("## The paper's claims, judged")
    assert "judged 2 of 3 claims: 1 reproduced, 1 not reproduced" in text
    assert "Left out (1, reasons in the table): left out." in text
    assert "| claim | paper value | measured | criterion | verdict |" in text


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


def _ddvc_metrics(order: dict[str, float]) -> dict:
    """Step figures of merit with the given dead zones and stick-slip durations."""
    met = {}
    for sig in ("positive step", "negative step"):
        for k, v in order.items():
            met[(k, sig)] = {"starting dead zone": v, "stick-slip duration": 10 * v,
                             "chattering amplitude": 1e-3 * v, "RMD": v}
    return met


def test_the_ddvc_verdicts_are_computed_from_the_numbers():
    """The same claims flip when the numbers do: the paper's order, then a tie."""
    full = ddvc_steering.Settings({"positive step": 3.0, "negative step": 3.0}, ())
    paper = _ddvc_metrics({"none": 0.25, "I-PD": 0.15, "ARC": 0.072})
    control = {"none": 0.03, "I-PD": 0.04, "ARC": 0.01}
    claims = {c.claim: c for c in ddvc_steering._claims(full, paper, control)}
    first = "Compensation shortens the starting dead zone (positive step, Fig. 5A)"
    assert claims[first].verdict == REPRODUCED
    assert claims["Starting dead zone durations (positive step)"].verdict == REPRODUCED
    assert claims["Stick-slip durations (positive step)"].verdict == NOT_REPRODUCED  # 10x
    tied = _ddvc_metrics({"none": 0.25, "I-PD": 0.15, "ARC": 0.15})
    claims = {c.claim: c for c in ddvc_steering._claims(full, tied, control)}
    assert claims[first].verdict == NOT_REPRODUCED
    assert "ARC = I-PD < none" in claims[first].measured
    quick = ddvc_steering.Settings({"positive step": 1.0, "negative step": 1.0}, ())
    claims = {c.claim: c for c in ddvc_steering._claims(quick, paper, control)}
    assert claims[first].verdict == REPRODUCED  # the dead zone ends within 1 s
    assert claims["Stick-slip durations (positive step)"].verdict == NOT_JUDGED


def test_the_hdd_verdicts_are_computed_from_the_numbers():
    def outcome(comp_ideal: float) -> Outcome:
        o = Outcome("hdd_ptos")
        for comp, obs in hdd_ptos.LOOPS:
            c = hdd_ptos.case("fig7", comp, obs)
            ss = comp_ideal if (comp, obs) == (True, False) else 1.0
            o.add(c, "steady-state |e| mean", ss)
            o.add(c, "steady-state |e| max", ss)
            if comp:
                o.add(c, "compensator share rms(i_c)/rms(i)", 0.04)
                o.add(c, "peak-to-peak i_c after settling (chatter)", 0.02)
        o.add("Lyapunov", "Delta = (k2 k_t k_v)^2 - 4 k1 k_t k_v", -1.0)
        return o

    name = "With the compensator the error goes to zero (Fig. 7(b), §3), ideal state feedback"
    assert {c.claim: c for c in hdd_ptos._claims(outcome(1e-3))}[name].verdict == REPRODUCED
    assert {c.claim: c for c in hdd_ptos._claims(outcome(0.5))}[name].verdict == NOT_REPRODUCED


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
        cli._run_scenario("fake", quick=True)
    assert (tmp_path / "fake" / "report.md").read_text() == "old report"
    assert (tmp_path / "fake" / "figure.png").exists()
    outcome = cli._run_scenario("fake", quick=False)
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
    text = "\n".join(cli.results_index(timings, tmp_path))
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
