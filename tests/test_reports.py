"""The report machinery: computed verdicts, ties and percentages, atomic results (a folder,
a scenario run through the CLI) and an index whose links resolve."""

from __future__ import annotations

import math
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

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
from cosim.scenarios import SCENARIOS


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

    monkeypatch.setattr(cli, "RESULTS", tmp_path)
    monkeypatch.setitem(SCENARIOS, "fake", SimpleNamespace(run=run))
    (tmp_path / "fake").mkdir()
    (tmp_path / "fake" / "report.md").write_text("old report")
    (tmp_path / "fake" / "figure.png").write_text("old figure")
    with pytest.raises(RuntimeError):
        cli._run("fake", quick=True)
    assert (tmp_path / "fake" / "report.md").read_text() == "old report"
    assert (tmp_path / "fake" / "figure.png").exists()
    outcome = cli._run("fake", quick=False)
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
