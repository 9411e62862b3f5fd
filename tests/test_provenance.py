"""Provenance records (``cosim.provenance``): JSON-safe, sensitive to every source file, FMU
build and parameter, and compared entry by entry."""

from __future__ import annotations

import json
import shutil

from conftest import REPO, in_dir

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
