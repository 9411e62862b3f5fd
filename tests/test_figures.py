"""The figure checks (``cosim.report.figure_problems``) and the legend placement of ``save``.

Each check is shown to fail on a figure with the defect it looks for, and to pass once the
defect is mended: zeros or a placeholder floor on a log axis, an axis without a unit or
without tick labels, a legend over the data (points or a line passing under it). The
study's plot is checked on a study result; every figure of every scenario's quick run is
checked in ``tests/test_reports.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import REPO, fast_lane

from cosim.accuracy.coupling_error import ALGORITHMS, CaseResult, plot
from cosim.reporting import report
from cosim.reporting.report import figure, figure_problems, positive, save
from cosim.scenarios import SCENARIOS


def drawn(fig):
    fig.tight_layout()
    fig.canvas.draw()
    return figure_problems(fig)


def test_zeros_on_a_log_axis_are_found_and_masking_them_mends_it():
    t = np.linspace(0.0, 1.0, 200)
    e = np.exp(-20 * t)
    e[100:] = 0.0
    fig, ax = figure()
    ax.semilogy(t, e, label="error")
    ax.set(xlabel="t [s]", ylabel="|e| [m]")
    assert any("zero or negative values plotted" in p for p in drawn(fig))
    fig, ax = figure()
    masked, zeros = positive(e)
    assert zeros == 100 and np.isnan(masked[100:]).all() and np.all(masked[:100] == e[:100])
    ax.semilogy(t, masked, label="error")
    ax.set(xlabel="t [s]", ylabel="|e| [m]")
    assert drawn(fig) == []


def test_a_placeholder_floor_that_flattens_the_curves_is_found():
    t = np.linspace(0.0, 1.0, 200)
    e = np.maximum(np.where(t < 0.5, np.exp(-20 * t), 0.0), 1e-300)
    fig, ax = figure()
    ax.semilogy(t, e)
    ax.set(xlabel="t [s]", ylabel="|e| [m]")
    assert any("decades" in p for p in drawn(fig))


def test_log_limits_far_beyond_the_data_are_found():
    fig, ax = figure()
    ax.semilogy([0.0, 1.0], [1e-3, 1e-2])
    ax.set(xlabel="t [s]", ylabel="|e| [m]", ylim=(1e-12, 1.0))
    assert any("reach far beyond the data" in p for p in drawn(fig))


def test_axes_need_a_quantity_a_unit_and_tick_labels():
    fig, ax = figure()
    ax.plot([0.0, 1.0], [0.0, 1.0])
    ax.set(xlabel="t", ylabel="")
    problems = drawn(fig)
    assert any("names no unit" in p for p in problems)
    assert any("y axis has no label" in p for p in problems)
    fig, ax = figure()
    ax.plot([0.0, 1.0], [0.0, 1.0])
    ax.set(xlabel="t [s]", ylabel="x [m]")
    ax.set_yticklabels([])
    assert any("y axis has no tick labels" in p for p in drawn(fig))


def test_shared_axes_may_leave_inner_labels_to_the_outer_one():
    fig, axes = figure(3, 1, sharex=True)
    for ax in axes:
        ax.plot([0.0, 1.0], [0.0, 1.0])
        ax.set(ylabel="x [m]")
    axes[-1].set(xlabel="t [s]")
    assert drawn(fig) == []


def test_shared_log_axes_are_judged_on_their_common_data():
    fig, axes = figure(1, 2, sharey=True)
    axes[0].semilogy([0.0, 1.0], [1e-20, 1.0])
    axes[1].semilogy([0.0, 1.0], [1e-3, 1.0])
    for ax in axes:
        ax.set(xlabel="t [s]", ylabel="|e| [m]")
    assert drawn(fig) == []


def _crowded():
    fig, ax = figure()
    x = np.linspace(0.0, 1.0, 5000)
    for k in range(4):
        ax.plot(x, np.sin(40 * x + k), label=f"curve {k}")
    ax.set(xlabel="t [s]", ylabel="y [m]")
    ax.legend(loc="upper right")
    return fig


def test_a_legend_over_the_data_is_found():
    assert any("legend covers" in p for p in drawn(_crowded()))


def test_a_line_passing_under_the_legend_counts_even_without_a_point_inside():
    fig, ax = figure()
    ax.plot([0.0, 1.0], [0.9, 0.9], label="a reference level")  # two points, far apart
    ax.plot([0.0, 1.0], [0.0, 0.5], label="data")
    ax.set(xlabel="t [s]", ylabel="y [m]", ylim=(0.0, 1.0))
    ax.legend(loc="upper center")
    assert any("legend covers" in p for p in drawn(fig))


def test_save_moves_a_covering_legend_where_it_hides_nothing(tmp_path):
    seen = []
    with report.observing_figures(lambda path, fig: seen.append((path, figure_problems(fig)))):
        save(_crowded(), tmp_path / "crowded.png")
    assert seen == [(tmp_path / "crowded.png", [])]
    assert (tmp_path / "crowded.png").stat().st_size > 10_000


def test_observers_are_removed_after_the_block(tmp_path):
    seen = []
    with report.observing_figures(lambda path, fig: seen.append(path)):
        pass
    save(_crowded(), tmp_path / "x.png")
    assert seen == []


CASES = [case for m in SCENARIOS.values() for case in getattr(m, "STUDY", ())]
# The fast lane checks the cheapest study's plot; the others run in the slow lane.
FAST_PLOT = "presliding_S1e3"
STUDY_PLOTS = fast_lane(CASES, {FAST_PLOT}, key=lambda c: c.name)


@pytest.mark.parametrize("case", STUDY_PLOTS)
def test_the_study_plot_passes_the_checks(case, fmu_dir, monkeypatch, tmp_path):
    """A study result with an exact zero and a failed row, plotted as the study does."""
    monkeypatch.chdir(REPO)  # the study's systems find their FMUs in fmus/
    steps = [1e-3 / 2**j for j in range(3)]
    res = CaseResult(case, steps)
    for k, alg in enumerate(ALGORITHMS):
        for j, h in enumerate(steps):
            error = 0.0 if (k, j) == (0, 0) else (1e-6 * (k + 1) * (h / steps[0]) ** (k % 2 + 1))
            if alg.key == "iterative" and j == 2:
                error = math.nan
            res.rows.append({"algorithm": alg.key, "h": h, "error": error, "wall_s": 0.1,
                             "fmu_steps": 1000 * 2**j * (k + 1), "iterations": 0, "note": ""})
    seen = []
    with report.observing_figures(lambda path, fig: seen.append(figure_problems(fig))):
        plot(res, tmp_path / "study.png")
    assert seen == [[]]
