"""Provenance records (``cosim.provenance``) and the study's use of them: a study is embedded
in a report only when it was made with the same code, FMUs and cases."""

from __future__ import annotations

import json
import shutil

from conftest import REPO, in_dir

from cosim.accuracy.coupling_error import PROVENANCE_FILE, case_provenance, report_section, stale
from cosim.provenance import differences, provenance, sources_hash
from cosim.scenarios import presliding_pid
from cosim.topologies.presliding import presliding_loop


def test_a_record_is_plain_json_and_equals_itself_after_a_round_trip():
    record = provenance(parameters={"case": presliding_pid.STUDY[0], "h": (1e-3, 5e-4),
                                    "inf": float("inf")})
    assert record["project"] == "frictioncosim" and record["version"]
    assert len(record["sources"]) == 16
    again = json.loads(json.dumps(record))
    assert again == record and differences(again, record) == []
    assert record["parameters"]["h"] == [1e-3, 5e-4] and record["parameters"]["inf"] == "inf"


def test_the_sources_hash_follows_every_source_file(tmp_path):
    for package in ("components", "cosim"):
        shutil.copytree(REPO / package, tmp_path / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    before = sources_hash(tmp_path)
    assert before == sources_hash(REPO)
    f = tmp_path / "components" / "friction" / "lugre.py"
    f.write_text(f.read_text() + "\n# an edit\n")
    assert sources_hash(tmp_path) != before


def test_a_system_record_names_each_fmu_build_and_parameter(fmu_dir):
    system = in_dir(presliding_loop(1e3), fmu_dir)
    record = provenance(system)
    friction = record["fmus"]["friction"]
    assert friction["model"] == "PreslidingFrictionTranslational"
    assert len(friction["guid"]) >= 32 and len(friction["build"]) == 12
    assert friction["parameters"]["S"] == 1e3
    assert "mass.x -> friction.x" in record["connections"]
    other = provenance(system.with_parameters("friction", S=1e4))
    assert differences(record, other) == ["fmus.friction.parameters.S: 1000.0 -> 10000.0"]


def test_differences_name_every_changed_or_missing_entry():
    a = {"sources": "1", "fmus": {"pid": {"guid": "x"}}, "gone": 1}
    b = {"sources": "2", "fmus": {"pid": {"guid": "y"}}, "new": 2}
    assert differences(a, b) == ["fmus.pid.guid: 'x' -> 'y'", "gone: 1 -> '<absent>'",
                                 "new: '<absent>' -> 2", "sources: '1' -> '2'"]
    assert differences(None, b) == ["record: none recorded"]


def test_a_study_is_embedded_only_while_its_provenance_matches(fmu_dir, monkeypatch, tmp_path):
    monkeypatch.chdir(REPO)  # the study cases find their FMUs in fmus/
    cases = presliding_pid.STUDY
    study = tmp_path / "study"
    section = report_section(tmp_path, "presliding_pid", "1 ms", cases)
    assert "not there yet" in section and "cosim study presliding_pid" in section
    study.mkdir()
    (study / "study.md").write_text("# Coupling-error study\n\nthe study's text ![a](a.png)\n")
    assert stale(study, cases) == ["no readable provenance (study.json) beside study.md"]
    record = {"quick": False, "cases": {c.name: case_provenance(c) for c in cases}}
    (study / PROVENANCE_FILE).write_text(json.dumps(record))
    assert stale(study, cases) == []
    section = report_section(tmp_path, "presliding_pid", "1 ms", cases)
    assert "the study's text ![a](study/a.png)" in section and "matches this run" in section
    record["cases"][cases[0].name]["sources"] = "0" * 16
    (study / PROVENANCE_FILE).write_text(json.dumps(record))
    why = stale(study, cases)
    assert why == [f"{cases[0].name}: sources: '{'0' * 16}' -> '{sources_hash()}'"]
    section = report_section(tmp_path, "presliding_pid", "1 ms", cases)
    assert "is stale" in section and "cosim study presliding_pid" in section
    assert "the study's text" not in section
