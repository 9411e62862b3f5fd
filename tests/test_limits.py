"""Bad input caught before anything is allocated or written out of place: a horizon of more
communication steps than the float grid holds, buffers beyond the recording limit (also
from an SSP's DefaultExperiment), a sweep name that would leave the results folder. Each
is one line and exit 2 from the ``cosim`` command."""

from __future__ import annotations

import pytest
from conftest import in_dir
from cosim.master import Simulation, n_steps, simulate
from cosim.recorder import RECORD_LIMIT

from cosim import cli
from cosim.errors import OptionError
from cosim.ssp import Experiment, write_ssp
from cosim.sweep import load_spec
from cosim.sweep.spec import SpecError
from cosim.topologies.presliding import presliding_loop


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: "), err
    return err[0]


def test_a_horizon_of_more_than_2_53_steps_is_refused():
    with pytest.raises(OptionError, match=r"1e-300 s is inf communication steps: more than "
                                          r"2\*\*53"):
        n_steps(0.0, 1e300, 1e-300)
    with pytest.raises(OptionError, match="1e\\+16 communication steps"):
        n_steps(0.0, 1e13, 1e-3)
    assert n_steps(0.0, 2.0**40 * 0.5, 0.5) == 2**40  # a long but exact grid is fine


def test_the_cli_refuses_stop_1e300_step_1e_300_in_one_line(fmu_dir, capsys, no_instantiation):
    code = cli.main(["run", str(fmu_dir / "UnitMass.fmu"), "--stop", "1e300", "--step",
                     "1e-300"])
    assert code == 2
    assert "more than 2**53" in _one_line(capsys)


def test_buffers_beyond_the_limit_are_refused_before_instantiation(fmu_dir,
                                                                   no_instantiation):
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    sim = Simulation(system, 1e-3)
    columns = len(sim.plan.names) + 1
    n = RECORD_LIMIT // (8 * columns)  # just beyond the limit with the two extra rows
    with pytest.raises(OptionError, match=rf"recording {n + 2} points x {columns} columns "
                       r"would need 1 GiB, more than the limit of 1 GiB"):
        sim.run(n * 1e-3)
    with pytest.raises(OptionError, match="GiB"):  # the same through simulate
        simulate(system, 1e6, 1e-6)
    assert sim.execution is None


def test_recording_fewer_points_or_outputs_fits(fmu_dir, no_instantiation):
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    sim = Simulation(system, 1e-3)
    n = RECORD_LIMIT // (8 * (len(sim.plan.names) + 1))
    for kwargs in ({"decimation": 2}, {"record": ["mass.x"]}):
        with pytest.raises(AssertionError, match="instantiated FMUs"):  # passed the check
            sim.run(n * 1e-3, **kwargs)


def test_an_ssp_whose_horizon_needs_gib_of_buffers_exits_2(fmu_dir, tmp_path, capsys,
                                                           monkeypatch):
    monkeypatch.setenv("COSIM_RESULTS_DIR", str(tmp_path / "results"))
    path = write_ssp(in_dir(presliding_loop(S=1e3), fmu_dir), tmp_path / "long.ssp",
                     experiment=Experiment(0.0, 1e5, 1e-6))
    assert cli.main(["run", str(path)]) == 2
    line = _one_line(capsys)
    assert "recording 100000000002 points" in line and "more than the limit" in line
    assert not (tmp_path / "results").exists()


def test_a_sweep_name_leaving_the_results_folder_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COSIM_RESULTS_DIR", str(tmp_path / "results"))
    spec = tmp_path / "specs" / "escape.toml"
    spec.parent.mkdir()
    for name in ("../../escape", "/tmp/escape", "..", "a\\\\b", ""):
        spec.write_text(f'name = "{name}"\ntopology = "presliding"\nstop = 0.1\nstep = 1e-3\n')
        with pytest.raises(SpecError, match="is not a plain folder name"):
            load_spec(spec)
        assert cli.main(["sweep", str(spec)]) == 2
        assert f"{spec}: name: " in _one_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["specs"]
    assert [p.name for p in spec.parent.iterdir()] == ["escape.toml"]
