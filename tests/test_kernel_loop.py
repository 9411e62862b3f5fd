"""The kernel loop (``cosim.kernel_loop``) computes the co-simulation's numbers, bitwise.

The presliding step refinement runs on it, so its numbers must be the ones the FMUs give:
every output, every time stamp, at the scenario's steps (1 ms and a refined 0.1 ms), for a
stiffness with and without velocity reversals, recorded in full and decimated. What the
master would run otherwise (multi-rate, another kind of FMU) is refused; a kernel that
fails where its FMU would refuse is a run error naming the instance and the time (a loop
with an FMU that no kernel describes is refused by ``reference_kernels``, as for the
monolithic reference).
"""

from __future__ import annotations

import pytest
from conftest import in_dir, isolated

from cosim.accuracy.kernel_loop import simulate_kernels
from cosim.engine.master import simulate
from cosim.errors import OptionError, RunError
from cosim.topologies.presliding import presliding_loop, reduced_loop


def _both(system, stop, step, **kw):
    fmus = simulate(system, stop, step, **kw)
    kernels = simulate_kernels(system, stop, step, **kw)
    return (fmus.time.tobytes() == kernels.time.tobytes(),
            fmus.data.tobytes() == kernels.data.tobytes(),
            (fmus.names, fmus.units) == (kernels.names, kernels.units), len(kernels))


@pytest.mark.parametrize("S,step,stop,kw", [
    (1e3, 1e-3, 2.0, {}),
    (1e5, 1e-3, 2.0, {}),
    (1e5, 1e-4, 0.5, {"record": ["mass.x", "mass.v", "pid.e"], "decimation": 10}),
])
def test_the_presliding_loop_is_the_co_simulation_bitwise(fmu_dir, S, step, stop, kw):
    same_time, same_data, same_columns, rows = isolated(
        _both, in_dir(presliding_loop(S), fmu_dir), stop, step, **kw)
    assert same_time and same_data and same_columns
    assert rows == round(stop / step) // kw.get("decimation", 1) + 1


def test_the_reduced_loop_is_the_co_simulation_bitwise(fmu_dir):
    assert isolated(_both, in_dir(reduced_loop(1.0), fmu_dir), 1.0, 1e-3)[:3] == (
        True, True, True)


def test_what_the_kernel_loop_cannot_run_is_refused(fmu_dir):
    multirate = in_dir(presliding_loop(1e3), fmu_dir).replace_instance("pid", step=2e-3)
    with pytest.raises(OptionError, match="one rate"):
        simulate_kernels(multirate, 0.01, 1e-3)
    with pytest.raises(OptionError, match="cannot record"):
        simulate_kernels(in_dir(presliding_loop(1e3), fmu_dir), 0.01, 1e-3, record=["pid.z"])


def test_a_diverging_loop_is_a_run_error_naming_instance_and_time(fmu_dir):
    """The master's failing case (test_master_core): a 1e15 N/m 'spring' on 1e-12 kg."""
    system = in_dir(presliding_loop(S=1e3), fmu_dir)
    system = system.with_parameters("mass", m=1e-12).with_parameters(
        "pid", Kp=1e15, u_min=-1e300, u_max=1e300)
    with pytest.raises(RunError, match="instance 'mass' at t = 0.01.*non-finite output"):
        simulate_kernels(system, 1.0, 1e-3)
