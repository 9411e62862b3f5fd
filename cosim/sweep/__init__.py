"""Sweeps: thousands of closed-loop runs of one topology over varied parameters.

``run_sweep(spec)`` runs a spec (``SweepSpec``, a TOML file read by ``load_spec``, or its
data) on a local pool of supervised worker processes, or with ``scheduler="tcp://..."`` on
a Dask cluster, and appends one row per run to a Parquet dataset; ``cosim sweep SPEC`` is
the command. Modules: ``spec`` (the spec, its topology and its runs), ``measures`` (the
metric registry), ``worker`` (one run, the supervised process), ``local`` and ``cluster``
(the executors), ``store`` (the dataset), ``progress``, ``plots`` (summary and figures),
``runner`` (``run_sweep``).
"""

from .measures import METRICS, Metric
from .result import SweepResult
from .runner import prepare, run_sweep
from .spec import Distribution, MetricSpec, SpecError, SweepSpec, Values, cases, load_spec

__all__ = ["METRICS", "Distribution", "Metric", "MetricSpec", "SpecError", "SweepResult",
           "SweepSpec", "Values", "cases", "load_spec", "prepare", "run_sweep"]
