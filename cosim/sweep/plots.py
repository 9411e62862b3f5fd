"""What a person looks at after a sweep: a summary table and three kinds of figure.

- ``summary.md``: runs per status (and how many were run again after their worker was lost),
  the seed of the draws, per metric its unit, count, mean, standard deviation,
  min, 5 %, median, 95 % and max over the ok runs that gave a value, and the failed runs with
  their one-line reasons;
- ``<metric>_vs_parameters.png``: the metric against each varied parameter: every run as
  a dot, the median with the 25-75 % and 5-95 % bands (per grid value, or per quantile bin
  of a sampled parameter); failed runs as red crosses along the bottom at their parameter
  value;
- ``<metric>_heatmap.png``: the median metric over the first two parameters (grid cells,
  or bins of sampled parameters), failed runs as red crosses at their parameter values;
- ``distributions.png``: a histogram of each metric, with the count of runs without a
  value in the legend.

Axes are logarithmic where the parameter was spaced or drawn logarithmically, or where
the values span more than two decades.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..atomic import replacing, write_text  # noqa: E402
from .spec import Distribution, Values  # noqa: E402
from .store import roles, units  # noqa: E402

if TYPE_CHECKING:
    from .result import SweepResult

FAILED_STYLE: dict[str, Any] = {"marker": "x", "color": "tab:red", "linestyle": "none",
                                "markersize": 7}
MAX_LEVELS = 30  # a parameter with at most this many distinct values is plotted per value


def label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit and unit != "1" else f"{name} [-]"


def fmt(x: float) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:.4g}"


def wide(values: np.ndarray) -> bool:
    """Positive values spanning more than two decades."""
    v = values[np.isfinite(values)]
    return bool(len(v)) and bool(np.all(v > 0)) and float(v.max() / v.min()) > 100.0


def summary(result: SweepResult) -> str:
    """The markdown summary: statuses, one row per metric, the failed runs."""
    t = result.table
    u, r = units(t.schema), roles(t.schema)
    counts = result.counts()
    lines = [f"# Sweep {result.spec.name}", "",
             f"{result.total} runs in the spec; {result.table.num_rows} stored in "
             f"`{result.dataset}` ({result.ran} made now, {result.skipped} already stored"
             f"{', interrupted' if result.interrupted else ''}; {result.executor}). "
             + ", ".join(f"{n} {s}" for s, n in counts.items()) + "."
             + (f" {result.retried} lost with their worker and run again." if result.retried
                else ""), "",
             *([result.seed_note[0].upper() + result.seed_note[1:] + ".", ""]
               if result.seed_note else []),
             "| metric | unit | ok runs with a value | mean | std | min | 5 % | median | 95 % "
             "| max |", "|---|---|---|---|---|---|---|---|---|---|"]
    ok = np.array(t.column("status").to_pylist()) == "ok"
    for name in (n for n in t.column_names if r.get(n) == "metric"):
        v = np.array(t.column(name).to_pylist(), dtype=float)[ok]
        v = v[np.isfinite(v)]
        if len(v):
            q = np.percentile(v, [5, 50, 95])
            stats = [v.mean(), v.std(), v.min(), q[0], q[1], q[2], v.max()]
        else:
            stats = [float("nan")] * 7
        lines.append(f"| {name} | {u.get(name) or '-'} | {len(v)} | "
                     + " | ".join(fmt(x) for x in stats) + " |")
    failed = [row for row in t.select(["index", "status", "message"]).to_pylist()
              if row["status"] != "ok"]
    if failed:
        lines += ["", f"Failed runs ({len(failed)}):", "", "| run | status | reason |",
                  "|---|---|---|"]
        for row in failed[:50]:
            lines.append(f"| {row['index']} | {row['status']} | "
                         f"{str(row['message']).replace('|', '/')} |")
        if len(failed) > 50:
            lines.append(f"| ... | | {len(failed) - 50} more in the dataset |")
    return "\n".join(lines) + "\n"


def _log_parameter(result: SweepResult, name: str, x: np.ndarray) -> bool:
    v = result.spec.parameters.get(name)
    return bool(isinstance(v, Values | Distribution) and v.log and np.all(x > 0)) or wide(x)


def _bands(ax: Any, x: np.ndarray, y: np.ndarray, log_x: bool) -> None:
    """Median line and 25-75 / 5-95 % bands of y per distinct x, or per quantile bin."""
    levels = np.unique(x)
    if len(levels) <= MAX_LEVELS:
        groups = [(lv, y[x == lv]) for lv in levels]
    else:
        edges = np.unique(np.quantile(x, np.linspace(0, 1, 11)))
        idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
        centre = np.sqrt(edges[:-1] * edges[1:]) if log_x else (edges[:-1] + edges[1:]) / 2
        groups = [(centre[k], y[idx == k]) for k in range(len(edges) - 1)]
    groups = [(c, g) for c, g in groups if len(g)]
    if not groups:
        return
    xs = np.array([c for c, _ in groups])
    q = np.array([np.percentile(g, [5, 25, 50, 75, 95]) for _, g in groups])
    ax.fill_between(xs, q[:, 0], q[:, 4], color="tab:blue", alpha=0.15, lw=0)
    ax.fill_between(xs, q[:, 1], q[:, 3], color="tab:blue", alpha=0.3, lw=0)
    ax.plot(xs, q[:, 2], color="tab:blue", lw=1.5)


def _legend_handles(n_ok: int, n_failed: int) -> list[Any]:
    return [Line2D([], [], marker=".", color="0.3", linestyle="none",
                   label=f"runs ({n_ok} with a value)"),
            Line2D([], [], color="tab:blue", lw=1.5, label="median"),
            Patch(color="tab:blue", alpha=0.45, label="25-75 %"),
            Patch(color="tab:blue", alpha=0.15, label="5-95 %"),
            Line2D([], [], label=f"failed or no value ({n_failed}), at the bottom",
                   **FAILED_STYLE)]


def metric_vs_parameters(result: SweepResult, metric: str, path: Path) -> Path:
    t = result.table
    u = units(t.schema)
    params = list(result.spec.parameters)
    y = np.array(t.column(metric).to_pylist(), dtype=float)
    good = np.isfinite(y) & (np.array(t.column("status").to_pylist()) == "ok")
    fig, axes = plt.subplots(1, len(params), figsize=(4.2 * len(params) + 0.6, 4.0),
                             squeeze=False, sharey=True, layout="constrained")
    log_y = wide(y[good])
    for ax, p in zip(axes[0], params):
        x = np.array(t.column(p).to_pylist(), dtype=float)
        log_x = _log_parameter(result, p, x)
        ax.plot(x[good], y[good], ".", color="0.3", ms=3, alpha=0.6)
        if good.any():
            _bands(ax, x[good], y[good], log_x)
        if (~good).any():  # at the bottom, at their parameter values
            ax.plot(x[~good], np.full((~good).sum(), 0.02),
                    transform=ax.get_xaxis_transform(), **FAILED_STYLE)
        ax.set_xscale("log" if log_x else "linear")
        ax.set_xlabel(label(p, u.get(p, "")))
        ax.grid(True, alpha=0.3)
    axes[0][0].set_yscale("log" if log_y else "linear")
    axes[0][0].set_ylabel(label(metric, u.get(metric, "")))
    fig.suptitle(f"{result.spec.name}: {metric} against each parameter "
                 f"({len(y)} runs)")
    fig.legend(handles=_legend_handles(int(good.sum()), int((~good).sum())),
               loc="outside lower center", ncol=3, frameon=False, fontsize="small")
    return _save(fig, path)


def _edges(x: np.ndarray, log: bool) -> tuple[np.ndarray, np.ndarray, bool]:
    """Cell edges and cell index of each x: one cell per grid value, else 8 bins."""
    levels = np.unique(x)
    if len(levels) <= MAX_LEVELS:
        return np.arange(len(levels) + 1) - 0.5, np.searchsorted(levels, x), True
    edges = np.geomspace(x.min(), x.max(), 9) if log else np.linspace(x.min(), x.max(), 9)
    return edges, np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 7), False


def heatmap(result: SweepResult, metric: str, path: Path) -> Path:
    t = result.table
    u = units(t.schema)
    px, py = list(result.spec.parameters)[:2]
    x = np.array(t.column(px).to_pylist(), dtype=float)
    y = np.array(t.column(py).to_pylist(), dtype=float)
    z = np.array(t.column(metric).to_pylist(), dtype=float)
    good = np.isfinite(z) & (np.array(t.column("status").to_pylist()) == "ok")
    lx, ly = _log_parameter(result, px, x), _log_parameter(result, py, y)
    ex, ix, gx = _edges(x, lx)
    ey, iy, gy = _edges(y, ly)
    grid = np.full((len(ey) - 1, len(ex) - 1), np.nan)
    for i in range(len(ex) - 1):
        for j in range(len(ey) - 1):
            cell = good & (ix == i) & (iy == j)
            if cell.any():
                grid[j, i] = np.median(z[cell])
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
    log_z = wide(z[good])
    norm = LogNorm() if log_z else Normalize()
    mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(grid), cmap=cmap, norm=norm)
    fig.colorbar(mesh, ax=ax, label=f"median {label(metric, u.get(metric, ''))}")
    fx = ix[~good] if gx else x[~good]
    fy = iy[~good] if gy else y[~good]
    ax.plot(fx, fy, **FAILED_STYLE)
    for axis, grid_like, levels, log, edges in (("x", gx, np.unique(x), lx, ex),
                                                 ("y", gy, np.unique(y), ly, ey)):
        if grid_like:
            ticks = np.arange(len(levels))
            getattr(ax, f"set_{axis}ticks")(ticks, [f"{v:.3g}" for v in levels])
        else:
            getattr(ax, f"set_{axis}scale")("log" if log else "linear")
            getattr(ax, f"set_{axis}lim")(edges[0], edges[-1])
    ax.set_xlabel(label(px, u.get(px, "")))
    ax.set_ylabel(label(py, u.get(py, "")))
    ax.set_title(f"{result.spec.name}: median {metric}")
    ax.legend(handles=[Patch(color="0.85", label="no run with a value"),
                       Line2D([], [], label=f"failed or no value ({int((~good).sum())})",
                              **FAILED_STYLE)],
              loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False,
              fontsize="small")
    fig.tight_layout()
    return _save(fig, path)


def distributions(result: SweepResult, metrics: list[str], path: Path) -> Path:
    t = result.table
    u = units(t.schema)
    cols = min(3, len(metrics))
    rows = -(-len(metrics) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.3 * cols, 3.4 * rows), squeeze=False)
    status = np.array(t.column("status").to_pylist())
    for ax, m in zip(axes.flat, metrics):
        v = np.array(t.column(m).to_pylist(), dtype=float)
        good = np.isfinite(v) & (status == "ok")
        values = v[good]
        if wide(values):
            ax.hist(values, bins=np.geomspace(values.min(), values.max(), 30), color="tab:blue")
            ax.set_xscale("log")
        elif len(values):
            ax.hist(values, bins=30, color="tab:blue")
        ax.set_xlabel(label(m, u.get(m, "")))
        ax.set_ylabel("runs")
        ax.legend(handles=[Patch(color="tab:blue", label=f"{len(values)} runs with a value"),
                           Line2D([], [], label=f"{int((~good).sum())} failed or no value "
                                  "(not shown)", **FAILED_STYLE)],
                  loc="upper center", bbox_to_anchor=(0.5, -0.22), frameon=False,
                  fontsize="small")
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.suptitle(f"{result.spec.name}: distribution of each metric ({t.num_rows} runs)")
    fig.tight_layout()
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".") or "png")
    plt.close(fig)
    return path


def write_report(result: SweepResult) -> tuple[str, list[Path]]:
    """Write ``summary.md`` and the plots beside the dataset (in ``plots/``)."""
    text = summary(result)
    write_text(result.path / "summary.md", text)
    r = roles(result.table.schema)
    metrics = [n for n in result.table.column_names if r.get(n) == "metric"]
    out = result.path / "plots"
    paths = []
    if metrics:
        paths.append(distributions(result, metrics, out / "distributions.png"))
    for m in metrics:
        if result.spec.parameters:
            paths.append(metric_vs_parameters(result, m, out / f"{safe(m)}_vs_parameters.png"))
        if len(result.spec.parameters) >= 2:
            paths.append(heatmap(result, m, out / f"{safe(m)}_heatmap.png"))
    return text, paths


def safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
