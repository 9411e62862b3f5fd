"""Generated straight-line Python functions, their objects bound as closure variables.

The hot path (``cosim.hotpath``) and the monolithic reference's exchange
(``cosim.reference``) write a sequence of calls as the source of one function that is
called at every communication step or right-hand side evaluation. The objects it uses
(C functions, handles, buffers, kernels' dicts and methods) are the closure variables of
an enclosing function, read as fast as locals; as keyword-only defaults CPython would fill
each of them in at every call (about 9 ns apiece: 1 us per call of a 7-FMU step).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

_CODE: dict[str, Any] = {}  # source -> code object


def closure(name: str, params: str, lines: Sequence[str], ns: Mapping[str, Any],
            filename: str) -> Callable[..., Any]:
    """``def name(params)`` running ``lines``, every name of ``ns`` bound to its object;
    compiled once per source (later uses only bind new objects). The source is kept on the
    function as ``__source__``."""
    body = "\n".join("        " + line for line in lines) or "        pass"
    source = (f"def _bind({', '.join(ns)}):\n    def {name}({params}):\n{body}\n"
              f"    return {name}\n")
    code = _CODE.get(source)
    if code is None:
        code = _CODE[source] = compile(source, filename, "exec")
    scope: dict[str, Any] = {}
    exec(code, scope)  # noqa: S102 - our own generated source
    fn: Callable[..., Any] = scope["_bind"](**ns)
    fn.__source__ = source  # type: ignore[attr-defined]
    return fn
