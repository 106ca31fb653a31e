"""Safe math expressions in one variable ``t``, compiled to vectorised numpy.

Scenario files describe motions such as ``x = "2*sin(t/13)**2 + t/20"``. The text is parsed with :mod:`ast`
and only a small whitelist of node types is accepted; the tree is then turned into nested numpy closures.
User text is never passed to ``eval``/``exec``/``compile`` — there is no path from a scenario file to Python
code execution.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable

import numpy as np

__all__ = ["ALLOWED_FUNCTIONS", "ALLOWED_NAMES", "ExprError", "compile_expr"]

Vectorised = Callable[[np.ndarray], np.ndarray]

ALLOWED_FUNCTIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "log": np.log,
    "sqrt": np.sqrt,
    "abs": np.abs,
}
ALLOWED_NAMES = ("t", "pi")

MAX_EXPR_CHARS = 1000
MAX_NODES = 200
# Exponents this large are never a motion model, only an overflow (or a denial of service in exact arithmetic).
MAX_ABS_EXPONENT = 16.0

_BINARY: dict[type, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    ast.Add: np.add,
    ast.Sub: np.subtract,
    ast.Mult: np.multiply,
    ast.Div: np.divide,
    ast.Pow: np.power,
}


class ExprError(ValueError):
    """An expression that is not in the accepted language; the message says what and where."""


def compile_expr(text: str) -> Vectorised:
    """Compile ``text`` to ``f(t: ndarray) -> ndarray`` (same shape as ``t``, float64).

    Raises :class:`ExprError` with a one-line reason for anything outside the language:
    numbers, ``t``, ``pi``, ``+ - * / **``, unary minus/plus, parentheses and calls of
    ``sin cos tan exp log sqrt abs`` with one argument.
    """
    if not isinstance(text, str):
        raise ExprError(f"expected a string expression, got {type(text).__name__}")
    if len(text) > MAX_EXPR_CHARS:
        raise ExprError(f"expression is {len(text)} characters long (at most {MAX_EXPR_CHARS})")
    if not text.strip():
        raise ExprError("expression is empty")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExprError(f"syntax error at column {exc.offset or 0}: {exc.msg}") from None
    nodes = sum(1 for _ in ast.walk(tree))
    if nodes > MAX_NODES:
        raise ExprError(f"expression has {nodes} syntax nodes (at most {MAX_NODES})")
    fn = _compile(tree.body)

    def evaluate(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        with np.errstate(all="ignore"):
            return np.broadcast_to(fn(t), t.shape).astype(float, copy=True)

    return evaluate


def _where(node: ast.AST) -> str:
    return f" at column {getattr(node, 'col_offset', 0) + 1}"


def _compile(node: ast.AST) -> Vectorised:
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ExprError(f"only numbers are allowed as constants, not {value!r}{_where(node)}")
        try:
            constant = float(value)
        except OverflowError:
            constant = math.inf
        if not math.isfinite(constant):
            raise ExprError(f"constant {str(value)[:20]} is too large{_where(node)}")
        return lambda t: np.full_like(t, constant)
    if isinstance(node, ast.Name):
        if node.id == "t":
            return lambda t: t
        if node.id == "pi":
            return lambda t: np.full_like(t, math.pi)
        raise ExprError(f"unknown name {node.id!r}{_where(node)} (allowed: {', '.join(ALLOWED_NAMES)})")
    if isinstance(node, ast.UnaryOp):
        operand = _compile(node.operand)
        if isinstance(node.op, ast.USub):
            return lambda t: -operand(t)
        if isinstance(node.op, ast.UAdd):
            return operand
        raise ExprError(f"operator {type(node.op).__name__} is not allowed{_where(node)}")
    if isinstance(node, ast.BinOp):
        op = _BINARY.get(type(node.op))
        if op is None:
            raise ExprError(f"operator {type(node.op).__name__} is not allowed{_where(node)} (allowed: + - * / **)")
        if isinstance(node.op, ast.Pow):
            _check_exponent(node.right)
        left, right = _compile(node.left), _compile(node.right)
        return lambda t: op(left(t), right(t))
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ExprError(f"only plain function calls are allowed{_where(node)}")
        name = node.func.id
        func = ALLOWED_FUNCTIONS.get(name)
        if func is None:
            raise ExprError(f"unknown function {name!r}{_where(node)} (allowed: {', '.join(ALLOWED_FUNCTIONS)})")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise ExprError(f"{name}() takes exactly one argument{_where(node)}")
        arg = _compile(node.args[0])
        return lambda t: func(arg(t))
    if isinstance(node, ast.Attribute):
        raise ExprError(f"attribute access is not allowed{_where(node)}")
    if isinstance(node, ast.Subscript):
        raise ExprError(f"subscripts are not allowed{_where(node)}")
    if isinstance(node, ast.Lambda):
        raise ExprError(f"lambdas are not allowed{_where(node)}")
    raise ExprError(f"{type(node).__name__} is not allowed in an expression{_where(node)}")


def _check_exponent(node: ast.AST) -> None:
    """Reject exponents that are literal numbers of absurd size (``9**9**9``, ``t**1e6``)."""
    value = _literal_value(node)
    if value is not None and abs(value) > MAX_ABS_EXPONENT:
        raise ExprError(f"exponent {value:g} is too large{_where(node)} (|exponent| <= {MAX_ABS_EXPONENT:g})")
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        # a tower like 2**2**9: the right-hand side is itself a power; bound its value
        base, exp = _literal_value(node.left), _literal_value(node.right)
        if base is not None and exp is not None:
            try:
                value = abs(base) ** exp
            except (OverflowError, ZeroDivisionError):
                value = math.inf
            if not math.isfinite(value) or value > MAX_ABS_EXPONENT:
                raise ExprError(f"exponent is too large{_where(node)} (|exponent| <= {MAX_ABS_EXPONENT:g})")


def _literal_value(node: ast.AST) -> float | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        try:
            return float(node.value)
        except OverflowError:
            return math.inf
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = _literal_value(node.operand)
        if inner is not None:
            return -inner if isinstance(node.op, ast.USub) else inner
    return None
