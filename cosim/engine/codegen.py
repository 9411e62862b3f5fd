"""Generated straight-line Python functions a person can read and debug.

The hot path (``cosim.hotpath``), the monolithic reference's exchange (``cosim.reference``)
and the kernel loop (``cosim.kernel_loop``) write a sequence of calls as the source of one
function that is called at every communication step or right-hand side evaluation.

- The objects it uses (C functions, handles, buffers, kernels' dicts and methods) are the
  closure variables of an enclosing function, read as fast as locals; as keyword-only
  defaults CPython would fill each of them in at every call (about 9 ns apiece: 1 us per
  call of a 7-FMU step).
- ``Names`` gives each object a name that says what it is (``mass_fmi2DoStep``,
  ``pid_set_vr``), so a line of the source reads as the call it makes.
- Each source is registered with ``linecache`` under a name that says what it is and
  which source it is (``<cosim exact step: reference pid mass friction 3f9a0c12>``), so a
  traceback through it shows the line; ``LOG.debug`` prints every new source (``cosim
  --log-level debug``).
"""

from __future__ import annotations

import hashlib
import keyword
import linecache
import logging
import re
from collections.abc import Callable, Sequence
from typing import Any

LOG = logging.getLogger("cosim")
_CODE: dict[tuple[str, str], Any] = {}  # (source, file name) -> code object


class Names(dict[str, Any]):
    """The generated function's closure variables by name; ``bind`` adds one."""

    def __init__(self, reserved: Sequence[str] = ()) -> None:
        super().__init__()
        self.reserved = set(reserved)  # the function's parameters and locals
        self._named: dict[tuple[int, str], str] = {}  # (object id, stem) -> its name

    def bind(self, obj: Any, stem: str) -> str:
        """A name for ``obj`` after ``stem`` (made an identifier; numbered when taken; the
        same object under the same stem keeps its name)."""
        base = re.sub(r"\W", "_", stem) or "v"
        if base[0].isdigit():
            base = "_" + base
        known = self._named.get((id(obj), base))
        if known is not None:
            return known
        name, k = base, 1
        while name in self or name in self.reserved or keyword.iskeyword(name):
            k += 1
            name = f"{base}_{k}"
        self[name] = obj
        self._named[(id(obj), base)] = name
        return name


def closure(name: str, params: str, lines: Sequence[str], ns: dict[str, Any],
            what: str) -> Callable[..., Any]:
    """``def name(params)`` running ``lines``, every name of ``ns`` bound to its object;
    compiled once per source and description ``what`` (later uses only bind new objects),
    its source in ``linecache`` as ``<cosim what HASH>`` and on the function as
    ``__source__``."""
    body = "\n".join("        " + line for line in lines) or "        pass"
    source = (f"def _bind({', '.join(ns)}):\n    def {name}({params}):\n{body}\n"
              f"    return {name}\n")
    digest = hashlib.sha1(source.encode(), usedforsecurity=False).hexdigest()[:8]
    filename = f"<cosim {what} {digest}>"
    code = _CODE.get((source, filename))
    if code is None:
        code = _CODE[(source, filename)] = compile(source, filename, "exec")
        linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
        LOG.debug("generated %s:\n%s", filename, source)
    scope: dict[str, Any] = {}
    exec(code, scope)  # noqa: S102 - our own generated source
    fn: Callable[..., Any] = scope["_bind"](**ns)
    fn.__source__ = source  # type: ignore[attr-defined]
    return fn
