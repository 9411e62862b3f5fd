"""Arithmetic expressions of declarations and ``--bound``: parsed once, evaluated safely.

An expression is Python arithmetic over names (an FMU's parameters and inputs, or a
contract's ports): numbers, ``+ - * / **``, unary minus, and the functions ``abs``, ``min``,
``max``, ``exp``, ``sqrt``. Nothing else parses (no attributes, no other calls), so a
declaration read from an FMU cannot run code. Division by zero follows IEEE 754 (``x / 0``
is +-inf for x != 0, NaN for 0 / 0), so ``4 * Fc / sigma1`` with ``sigma1 = 0`` is an
unbounded speed.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Iterable, Mapping

from ..errors import OptionError

_FUNCTIONS: dict[str, Callable[..., float]] = {
    "abs": abs, "min": min, "max": max, "exp": math.exp, "sqrt": math.sqrt}


def _divide(a: float, b: float) -> float:
    if b != 0.0:
        return a / b
    if a == 0.0 or math.isnan(a):
        return math.nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)


_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
    ast.Div: _divide, ast.Pow: lambda a, b: a ** b}


class ExpressionError(OptionError):
    """An expression that does not parse, or names something that is not there."""


class Expression:
    """A parsed expression; ``names`` are the names it reads."""

    def __init__(self, text: str, allowed: Iterable[str], what: str = "expression") -> None:
        self.text = text
        allowed = set(allowed)
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as exc:
            raise ExpressionError(f"{what} {text!r} does not parse: {exc.msg}") from None
        self.names: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Name) and node.id not in _FUNCTIONS:
                self.names.add(node.id)
            elif not isinstance(node, (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Call,
                                       ast.Constant, ast.Name, ast.Load, ast.USub, ast.UAdd,
                                       *_BINARY)):
                raise ExpressionError(f"{what} {text!r}: {type(node).__name__} is not "
                                      f"allowed (numbers, names, + - * / **, "
                                      f"{', '.join(_FUNCTIONS)})")
            if isinstance(node, ast.Call) and not (isinstance(node.func, ast.Name)
                                                   and node.func.id in _FUNCTIONS):
                raise ExpressionError(f"{what} {text!r}: only {', '.join(_FUNCTIONS)} may be "
                                      f"called")
            if isinstance(node, ast.Constant) and not isinstance(node.value, (int, float)):
                raise ExpressionError(f"{what} {text!r}: {node.value!r} is not a number")
        unknown = sorted(self.names - allowed)
        if unknown:
            raise ExpressionError(f"{what} {text!r} names {', '.join(map(repr, unknown))}, "
                                  f"which {'is' if len(unknown) == 1 else 'are'} not "
                                  f"there (have {', '.join(sorted(allowed)) or 'nothing'})")
        self._tree = tree.body

    def __call__(self, values: Mapping[str, float]) -> float:
        return float(self._eval(self._tree, values))

    def _eval(self, node: ast.expr, values: Mapping[str, float]) -> float:
        if isinstance(node, ast.Constant):
            assert isinstance(node.value, (int, float))
            return float(node.value)
        if isinstance(node, ast.Name):
            return float(values[node.id])
        if isinstance(node, ast.UnaryOp):
            x = self._eval(node.operand, values)
            return -x if isinstance(node.op, ast.USub) else x
        if isinstance(node, ast.BinOp):
            return _BINARY[type(node.op)](self._eval(node.left, values),
                                          self._eval(node.right, values))
        assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        return _FUNCTIONS[node.func.id](*(self._eval(a, values) for a in node.args))

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"
