"""The robustness studies (cosim.studies): their machinery, their specs, their runs.

Fast lane: the comparisons and statements on hand-made rows (ties are no benefit, the
benefit box, the Wilson interval against its formula), every study's sweeps checked
against its systems (parameters, outputs read, shared grids and draws of scheme and
baseline), the scenario's link to its study and the CLI's refusals. Slow lane: one small
study run (the hard-disk study on a two-point grid) checked against direct single runs;
every study's quick variant, its findings checked against direct ``simulate`` runs at two
of its points and its figures as a reader would; and a study whose compensation is
disabled (the compensated run made identical to its baseline) reports no benefit.

The studies' worker processes are forked children of the test process; the direct runs
are made in ``isolated`` children.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import in_dir, isolated

from cosim.cli import main
from cosim.reporting import report
from cosim.studies import analysis, studies, study, study_link
from cosim.studies.analysis import (
    BETTER,
    TIE,
    WORSE,
    Axis,
    MismatchMap,
    Resolution,
    beats,
    compare,
    pair,
    wilson,
)
from cosim.studies.run import run_study
from cosim.sweep import Distribution, prepare

NAMES = ("hdd_ptos_robustness", "tustin_ekf_robustness", "ddvc_steering_robustness",
         "presliding_pid_robustness")


# --- the comparisons, on hand-made rows -----------------------------------------------------
def rows(values: dict[tuple[float, float], float], metric: str = "m") -> list[dict]:
    return [{"a.x": x, "a.y": y, metric: v, "status": "ok"} for (x, y), v in values.items()]


AXES = (Axis("a.x", "x", 2.0), Axis("a.y", "y", 10.0))
GRID = [(x, y) for x in (1.0, 2.0, 3.0) for y in (5.0, 10.0, 15.0)]


def test_a_difference_within_the_resolution_is_a_tie_never_a_benefit():
    res = Resolution(absolute=0.1, relative=0.01)
    assert compare(1.0, 0.85, res) == BETTER
    assert compare(1.0, 0.95, res) == TIE and compare(1.0, 1.05, res) == TIE
    assert compare(1.0, 1.2, res) == WORSE
    assert compare(100.0, 99.5, res) == TIE  # 1% of 100 is the wider tolerance here
    assert compare(float("nan"), 1.0, res) == analysis.UNKNOWN


def test_the_benefit_box_is_the_largest_all_better_box_around_the_design_point():
    base = rows({p: 1.0 for p in GRID})
    # better everywhere except the corner x = 3, y = 15 (worse) and x = 1, y = 5 (a tie)
    scheme = rows({p: 2.0 if p == (3.0, 15.0) else 1.0 if p == (1.0, 5.0) else 0.5
                   for p in GRID})
    m = MismatchMap.build(pair(base, scheme, ("a.x", "a.y")), AXES, "m", "the error", "m",
                          Resolution(absolute=0.01))
    assert m.count(BETTER) == 7 and m.count(TIE) == 1 and m.count(WORSE) == 1
    assert m.design_index() == (1, 1)
    box = m.box()
    assert box is not None and box[0][0] <= 1.0 <= box[0][1] and box[1][0] <= 1.0 <= box[1][1]
    # the largest all-better boxes containing the design point hold 4 points (x 1-1.5 with
    # y 0.5-1, or x 0.5-1 with y 1-1.5); a whole row or column would take in a bad corner
    lo_x, hi_x = box[0]
    lo_y, hi_y = box[1]
    n = (round((hi_x - lo_x) / 0.5) + 1) * (round((hi_y - lo_y) / 0.5) + 1)
    assert n == 4
    text = m.statement("the scheme", "the baseline")
    assert "at 7 of 9 grid points" in text and "loses the benefit at 2 points (1 ties, 1 worse"\
        in text and "Worst case at x x 1.5, y x 1.5" in text
    assert m.worst().scales == (1.5, 1.5)


def test_a_scheme_equal_to_its_baseline_has_no_benefit_and_no_percentage():
    base = rows({p: 0.3 for p in GRID})
    m = MismatchMap.build(pair(base, base, ("a.x", "a.y")), AXES, "m", "the error", "m",
                          Resolution(absolute=1e-3))
    assert m.count(TIE) == 9 and m.box() is None
    text = m.statement("the scheme", "the baseline")
    assert "at 0 of 9 grid points (nowhere on the grid: 9 ties, 0 worse" in text
    assert "a tie within the resolution" in text and "%" not in text
    p = beats(pair(base, base, ("a.x", "a.y")), "m", Resolution(absolute=1e-3))
    assert (p.k, p.n) == (0, 9) and p.low == 0.0


def test_pairing_needs_every_scheme_row_to_find_its_baseline():
    base = rows({(1.0, 5.0): 1.0})
    with pytest.raises(ValueError, match="no baseline run"):
        pair(base, rows({(2.0, 5.0): 1.0}), ("a.x", "a.y"))


@pytest.mark.parametrize("k,n", [(0, 10), (7, 10), (19, 20), (150, 150)])
def test_the_wilson_interval_is_the_score_formula(k, n):
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low, high = wilson(k, n)
    assert low == pytest.approx(max(0.0, centre - half), abs=1e-12)
    assert high == pytest.approx(min(1.0, centre + half), abs=1e-12)


# --- the studies' specs, against their systems ----------------------------------------------
def test_the_four_studies_are_registered_each_with_its_scenario():
    assert sorted(studies()) == sorted(NAMES)
    from cosim.scenarios import SCENARIOS

    assert sorted(m.SCENARIO for m in studies().values()) == sorted(SCENARIOS)


@pytest.mark.parametrize("name", NAMES)
def test_every_sweep_of_a_study_checks_against_its_system(fmu_dir, name):
    """Parameters, the outputs the metrics read, horizons: prepared without a run, for
    both variants; a scheme's sweep and its baseline's share grids, seeds and draws."""
    for quick in (True, False):
        specs = study(name).specs(quick)
        for spec in specs.values():
            prepare(replace(spec, fmu_dir=fmu_dir))
        for key, spec in specs.items():
            if key.startswith("mc_"):
                assert spec.sampling == "monte-carlo" and spec.seed is not None
                others = [s for k, s in specs.items() if k.startswith("mc_")]
                assert all(s.seed == spec.seed and s.samples == spec.samples and
                           {n: v for n, v in s.parameters.items()
                            if isinstance(v, Distribution)} ==
                           {n: v for n, v in spec.parameters.items()
                            if isinstance(v, Distribution)} for s in others)


def test_the_full_variants_stay_within_their_horizons_and_grid_sizes():
    """The full variant is the larger one and never runs a shorter horizon."""
    for name in NAMES:
        quick, full = study(name).specs(True), study(name).specs(False)
        assert set(quick) <= set(full)
        for key in quick:
            n_q = len(_cases(quick[key]))
            n_f = len(_cases(full[key]))
            assert n_f >= n_q and (full[key].stop or 0) >= (quick[key].stop or 0)


def _cases(spec):
    from cosim.sweep import cases

    return cases(spec)


# --- the scenario's link, the CLI --------------------------------------------------------------
def test_a_scenario_report_links_to_its_study_once_the_study_report_exists(tmp_path,
                                                                           monkeypatch):
    monkeypatch.setenv("COSIM_RESULTS_DIR", str(tmp_path))
    out = tmp_path / "hdd_ptos"
    out.mkdir()
    assert "not made yet: run `cosim sweep hdd_ptos_robustness`" in study_link("hdd_ptos", out)
    report_md = tmp_path / "sweeps" / "hdd_ptos_robustness" / "report.md"
    report_md.parent.mkdir(parents=True)
    report_md.write_text("# study\n")
    text = study_link("hdd_ptos", out)
    link = text[text.index("](") + 2:text.rindex(")")]
    assert not os.path.isabs(link) and (out / link).resolve() == report_md.resolve()


@pytest.mark.parametrize("argv,message", [
    (["sweep", "hdd_ptos_robustnes"], "nor a registered study"),
    (["sweep", "{dir}/x.toml", "--quick"], "--quick: applies to a registered study"),
    (["sweep", "hdd_ptos_robustness", "--no-plots"], "--no-plots: a study always writes"),
])
def test_the_cli_refuses_what_does_not_apply_to_a_study(tmp_path, capsys, argv, message):
    (tmp_path / "x.toml").write_text('topology = "presliding"\n')
    assert main([a.replace("{dir}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


# --- runs, against direct single runs ---------------------------------------------------------
def _direct(name: str, sweep: str, point: dict[str, float], fmu_dir: Path) -> dict:
    """The sweep ``sweep`` of study ``name`` run once at ``point`` by ``simulate``, its
    metrics computed by the study's own metric functions."""
    from cosim.engine.master import simulate
    from cosim.sweep.measures import import_function
    from cosim.sweep.spec import resolve_topology

    spec = replace(study(name).specs(True)[sweep], fmu_dir=fmu_dir)
    topo = resolve_topology(spec)
    system = in_dir(topo.system, fmu_dir)
    by_inst: dict[str, dict[str, float]] = {}
    for key, v in point.items():
        inst, _, par = key.partition(".")
        by_inst.setdefault(inst, {})[par] = v
    for inst, pars in by_inst.items():
        system = system.with_parameters(inst, **pars)
    res = simulate(system, topo.stop, topo.step)
    res.info["parameters"] = dict(point)
    out = {}
    for m in spec.metrics:
        opts = {k: v for k, v in m.options.items() if k not in ("unit", "reads")}
        out[m.name] = import_function(m.function)(res, **opts)
    return out


def _check_points(name: str, out: Path, fmu_dir: Path, checks: list) -> None:
    """Each check: (finding index, base sweep, scheme sweep, metric, resolution, point):
    the finding's recorded values and verdict at the point equal the direct runs'."""
    data = json.loads((out / "findings.json").read_text())
    for index, base, scheme, metric, res, point, scales in checks:
        finding = data["findings"][index]
        recorded = next(p for p in finding["data"]["points"]
                        if np.allclose(p["scales"], scales, rtol=1e-9))
        b = isolated(_direct, name, base, point, fmu_dir)[metric]
        s = isolated(_direct, name, scheme, point, fmu_dir)[metric]
        assert recorded["base"] == pytest.approx(b, rel=1e-9, abs=1e-300), finding["topic"]
        assert recorded["scheme"] == pytest.approx(s, rel=1e-9, abs=1e-300), finding["topic"]
        assert recorded["verdict"] == compare(b, s, res), finding["topic"]


def _figure_problems(seen: list) -> list:
    return [(p, q) for p, q in seen if q]


def _run(name: str, out: Path, fmu_dir: Path, specs=None, quick: bool = True):
    seen: list = []
    specs = specs if specs is not None else study(name).specs(quick)
    specs = {k: replace(v, fmu_dir=fmu_dir) for k, v in specs.items()}
    with report.observing_figures(
            lambda path, fig: seen.append((path.name, report.figure_problems(fig)))):
        outcome = run_study(name, quick, out=out, workers=2, progress=False, specs=specs)
    assert _figure_problems(seen) == [] and len(seen) >= 1
    return outcome


@pytest.mark.slow
def test_a_small_hdd_study_runs_and_agrees_with_direct_runs(fmu_dir, tmp_path):
    """The hard-disk study on a two-point grid (the design point, Fc x 1.5)."""
    from cosim.studies import hdd
    from cosim.sweep import Values

    specs = hdd.specs(True)
    small = {}
    for key, spec in specs.items():
        p = dict(spec.parameters)
        if key.startswith("map_"):
            p = {"friction.Fc": Values((hdd.FC, 1.5 * hdd.FC)),
                 "friction.Fs": Values((hdd.FS,))}
        elif key.startswith("band_"):
            p = {**p, "friction.Fc": Values((hdd.FC,)),
                 "compensator.delta": Values((hdd.DELTA, 3 * hdd.DELTA))}
        else:
            spec = replace(spec, samples=1)
        small[key] = replace(spec, parameters=p)
    outcome = _run(hdd.NAME, tmp_path, fmu_dir, small)
    assert outcome.failed == 0 and outcome.runs == 8 + 4 + 4
    text = outcome.report.read_text()
    assert text.startswith(f"# {hdd.TITLE}") and "## Findings" in text
    assert "CPU time" in text and (tmp_path / "figures" / "maps.png").exists()
    _check_points(hdd.NAME, tmp_path, fmu_dir, [
        (0, "map_ptos_ideal", "map_comp_ideal", "sse", hdd.RES,
         {"friction.Fc": 1.5 * hdd.FC, "friction.Fs": hdd.FS}, (1.5, 1.0))])


QUICK_CHECKS = {
    # finding index, baseline sweep, scheme sweep, metric, resolution, point, its scales
    "hdd_ptos_robustness": lambda m: [
        (0, "map_ptos_ideal", "map_comp_ideal", "sse", m.RES,
         {"friction.Fc": m.FC, "friction.Fs": m.FS}, (1.0, 1.0)),
        (2, "map_ptos_observer", "map_comp_observer", "sse", m.RES,
         {"friction.Fc": 1.5 * m.FC, "friction.Fs": 0.5 * m.FS}, (1.5, 0.5))],
    "tustin_ekf_robustness": lambda m: [
        (0, "map_sine_nfc", "map_sine_wfc", "rmd", m.RES,
         {"friction.c0": m.TUSTIN["c0"], "friction.c2": m.TUSTIN["c2"],
          "sensor.sigma": m.SIGMA_N}, (1.0, 1.0)),
        (5, "map_square_nfc", "map_square_wfc", "pe", m.RES,
         {"friction.c0": 1.5 * m.TUSTIN["c0"], "friction.c2": m.TUSTIN["c2"],
          "sensor.sigma": m.SIGMA_N}, (1.5, 1.0))],
    "ddvc_steering_robustness": lambda m: [
        (0, "map_none", "map_ipd", "dead_zone", m.RESOLUTION["dead_zone"],
         {"friction_rudder.sigma0": m.SIGMA0, "friction_rudder.Fc": m.FC}, (1.0, 1.0)),
        (5, "map_none", "map_arc", "rmd", m.RESOLUTION["rmd"],
         {"friction_rudder.sigma0": 2.0 * m.SIGMA0, "friction_rudder.Fc": m.FC}, (2.0, 1.0))],
    "presliding_pid_robustness": lambda m: [
        (0, "map_pd", "map_ki24000", "sse", m.RES, {"friction.S": 1e3, "friction.Fc": m.FC},
         (1e3, 24000.0)),
        (0, "map_pd", "map_ki12000", "sse", m.RES, {"friction.S": 1e5, "friction.Fc": m.FC},
         (1e5, 12000.0))],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_a_quick_study_runs_and_its_findings_agree_with_direct_runs(fmu_dir, tmp_path, name):
    module = study(name)
    outcome = _run(name, tmp_path, fmu_dir)
    assert outcome.failed == 0 and outcome.cpu.total > 0
    data = json.loads((tmp_path / "findings.json").read_text())
    assert data["variant"] == "quick" and len(data["findings"]) == len(outcome.findings)
    _check_points(name, tmp_path, fmu_dir, QUICK_CHECKS[name](module))
    # a rerun resumes: nothing is run again, the findings are the same
    again = _run(name, tmp_path, fmu_dir)
    assert [f.statement for f in again.findings] == [f.statement for f in outcome.findings]


@pytest.mark.slow
def test_a_study_with_its_compensation_disabled_reports_no_benefit(fmu_dir, tmp_path):
    """The compensator's gain k1 = 0 makes its current zero: the compensated runs equal
    PTOS alone, so no point and no draw may show a benefit."""
    from cosim.studies import hdd
    from cosim.sweep import Values

    specs = {}
    for key, spec in hdd.specs(True).items():
        if "_comp_" in key or key.startswith("band_"):
            spec = replace(spec, parameters={**spec.parameters,
                                             "compensator.k1": Values((0.0,))})
        specs[key] = spec
    outcome = _run(hdd.NAME, tmp_path, fmu_dir, specs)
    data = json.loads((tmp_path / "findings.json").read_text())
    for f in data["findings"]:
        if "points" in f["data"] and f["topic"].startswith("Steady-state error"):
            assert {p["verdict"] for p in f["data"]["points"]} == {TIE}, f["topic"]
            assert all(p["base"] == p["scheme"] for p in f["data"]["points"])
            assert "at 0 of" in f["statement"] and "nowhere on the grid" in f["statement"]
        if f["topic"].startswith("Monte Carlo"):
            assert f["data"]["k"] == 0 and f["data"]["n"] > 0
        if f["topic"].startswith("Band"):
            assert all(r["verdict"] == TIE for r in f["data"]["rows"])
    assert outcome.failed == 0
