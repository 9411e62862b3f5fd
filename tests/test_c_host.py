"""A pythonfmu FMU in a non-Python host: a tiny C program (``tests/c_host/fmi2_host.c``,
dlopen + the FMI 2.0 calls) built with gcc runs UnitMass under the exports ``cosim fmu-env``
prints, and without them fails to load the binary (libpython is not linked)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest
from conftest import REPO
from fmpy import extract, read_model_description

from cosim.build.fmu_env import environment, exports

GCC = shutil.which("gcc")


def test_fmu_env_prints_the_three_exports():
    out = subprocess.run([sys.executable, "-m", "cosim.cli", "fmu-env"], cwd=REPO,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == exports()
    env = environment()
    assert set(env) == {"LD_PRELOAD", "PYTHONHOME", "PYTHONPATH"}
    assert os.path.exists(env["LD_PRELOAD"]) and "libpython3" in env["LD_PRELOAD"]
    assert env["PYTHONHOME"] == sys.base_prefix
    import numpy

    assert any(os.path.exists(os.path.join(d, "numpy", "__init__.py"))
               for d in env["PYTHONPATH"].split(os.pathsep)), numpy.__file__
    for k, v in env.items():
        assert f"export {k}=" in out.stdout and v in out.stdout


@pytest.mark.skipif(GCC is None, reason="gcc is not installed")
def test_c_host_runs_unit_mass(fmu_dir, tmp_path):
    exe = tmp_path / "fmi2_host"
    build = subprocess.run([GCC, "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                            str(REPO / "tests" / "c_host" / "fmi2_host.c"), "-ldl"],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr
    fmu = fmu_dir / "UnitMass.fmu"
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu), unzipdir=str(tmp_path / "UnitMass"))
    binary = os.path.join(unzip, "binaries", "linux64", "UnitMass.so")
    resources = "file://" + os.path.join(unzip, "resources")
    # u = 2 N on 1 kg from rest at x0 = 0 for 1000 steps of 1 ms: x = 1 m, v = 2 m/s exactly
    # (the rigid body is exact for held inputs; both are dyadic-exact here).
    args = [str(exe), binary, "UnitMass", md.guid, resources, "0.001", "1000",
            str(vr["u"]), "2.0", str(vr["x"]), str(vr["v"])]
    clean = {k: v for k, v in os.environ.items()
             if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    run = subprocess.run(args, env={**clean, **environment()}, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    got = dict(line.split() for line in run.stdout.splitlines())
    assert float(got[str(vr["x"])]) == pytest.approx(1.0, rel=1e-12)
    assert float(got[str(vr["v"])]) == pytest.approx(2.0, rel=1e-12)
    # without the exports the binary cannot even be loaded: libpython is not linked
    bare = subprocess.run(args, env=clean, capture_output=True, text=True, timeout=120)
    assert bare.returncode != 0
    assert "undefined symbol" in bare.stderr
