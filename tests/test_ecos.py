"""Ecos (``ecospy``: the ``ecos simulate`` program) as a third host of the exported packages.

The program is copied out of the ``ecospy`` package, made executable and run with
``LD_LIBRARY_PATH=<env>/lib`` (``cosim.ecos_host``); the tests skip, with the reason, only
when it cannot run here. Ecos runs the package with ``--parameterSet <package name>
--noParallel``: its dynamics are this master's delayed mode, and the outputs both record at
the same point of a step (those depending directly on no connected input) agree to the six
decimals of its CSV; an output that is a function of connected inputs only appears in Ecos's
CSV one row earlier. Without the parameter set the same outputs are far apart, so the
comparison sees the parameters.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import isolated

from cosim.engine.master import simulate
from cosim.errors import OptionError
from cosim.hosts.ecos_host import PRINT_PRECISION, ecos_program, recorded_alike, run_ecos
from cosim.ssp import export_topology, read_ssp


@pytest.fixture(scope="module")
def ecos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    try:
        return ecos_program(tmp_path_factory.mktemp("ecos"))
    except OptionError as exc:
        pytest.skip(str(exc))


def _delayed(system, stop: float, step: float) -> dict[str, np.ndarray]:
    res = simulate(system, stop, step, mode="delayed")
    return {"time": res.time, **{n: res[n] for n in res.names}}


@pytest.mark.slow
@pytest.mark.parametrize("name,stop,ssv,states,ahead", [
    ("presliding", 0.5, False, {"mass.x", "mass.v"}, {"friction.F", "mass.a", "pid.e"}),
    ("tustin_sine_wfc", 2.0, True, {"shaft.x", "shaft.v"}, set())])
def test_ecos_runs_an_exported_package_as_the_delayed_mode(name, stop, ssv, states, ahead,
                                                           ecos, fmu_dir, tmp_path):
    """``ahead``: outputs that are functions of connected inputs only (the friction force of
    the position, the mass's acceleration, the control error), which Ecos reads after it has
    set the new inputs: its row k is the delayed mode's row k + 1."""
    ssp = export_topology(name, tmp_path / f"{name}.ssp", fmu_dir, parameter_files=ssv)
    system, exp = read_ssp(ssp, extract_to=tmp_path / "x")
    theirs = run_ecos(ecos, ssp, stop, exp.step, name, tmp_path / "run")
    ours = isolated(_delayed, system, stop, exp.step)
    np.testing.assert_allclose(theirs["time"], ours["time"], rtol=0, atol=1e-12)
    alike = recorded_alike(system)
    assert states <= set(alike)
    for output in alike:
        d = np.abs(theirs[output] - ours[output])
        bound = PRINT_PRECISION + 1e-12 * np.abs(ours[output])
        assert np.all(d <= bound), (output, float(np.max(d - bound)))
    for output in ahead:
        assert output not in alike
        d = np.abs(theirs[output][:-1] - ours[output][1:])
        assert np.all(d <= PRINT_PRECISION + 1e-12 * np.abs(ours[output][1:])), output
    default = run_ecos(ecos, ssp, stop, exp.step, "no such set", tmp_path / "default")
    for output in states:  # the FMUs' defaults instead of the package's values
        assert np.max(np.abs(default[output] - ours[output])) > 1e-2, output
