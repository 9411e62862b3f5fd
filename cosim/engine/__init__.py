"""The co-simulation engine, split as libcosim's is.

- ``system``: the topology as data (``Instance``, ``Connection``, ``Transform``, ``System``)
  and its validation before anything is instantiated; ``units``: the unit rules;
- ``plan``: the exchange plan (``Get``, ``Set``, ``SolveLoop``) built once per system;
- ``execution``: the FMU instances and their FMI calls (``Slave``); ``model_exchange``: a
  Model Exchange FMU under the master's solver (``MESlave``);
- ``algorithm``: one class per coupling mode; ``hotpath`` compiles their calls into
  straight-line code (``codegen``), ``interpreter`` makes the same calls plainly;
- ``observer``, ``recorder``, ``finite``: what watches a run (recording, progress, the
  non-finite check);
- ``master``: ``simulate`` and ``Simulation``, the pipeline that drives them all.
"""
