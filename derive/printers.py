"""SymPy -> CasADi (Python source) and SymPy -> C99, through an explicit whitelist of functions.

Both printers print pre-CSE'd statements; templates only place them. Every expression is walked
before printing (``check_whitelist``): a node outside Add, Mul, Pow, symbols, finite real constants
and the whitelisted functions (and, for CasADi only, Piecewise and relationals) is an error naming
the scene, the function and the node, never a silent fallback or a string ``eval``. SymPy's own
C99 printer would otherwise print erf, atan, sinh, floor, sign, atan2, gamma, Max, Min itself and
M_LN10 for log(10); a constant subexpression is printed as one exact double literal instead.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from functools import cache

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.str import StrPrinter

from .backends import DOUBLE, CBackend
from .model import FunctionSpec, symbols_in

#: SymPy function -> (CasADi name, C99 name)
WHITELIST: dict[type, tuple[str, str]] = {
    sp.sin: ("ca.sin", "sin"),
    sp.cos: ("ca.cos", "cos"),
    sp.tan: ("ca.tan", "tan"),
    sp.tanh: ("ca.tanh", "tanh"),
    sp.exp: ("ca.exp", "exp"),
    sp.log: ("ca.log", "log"),
    sp.asin: ("ca.asin", "asin"),
    sp.acos: ("ca.acos", "acos"),
    sp.asinh: ("ca.asinh", "asinh"),
    sp.Abs: ("ca.fabs", "fabs"),
}


class UnsupportedFunction(ValueError):
    """An expression node the back end does not print; the message names scene, function and node."""


#: nodes every back end prints (besides the whitelisted functions and constants)
_STRUCTURE: tuple[type, ...] = (sp.Add, sp.Mul, sp.Pow, sp.Symbol)
#: nodes only the CasADi back end prints (ca.if_else and SX comparisons)
_CASADI_ONLY: tuple[type, ...] = (sp.Piecewise, sp.functions.elementary.piecewise.ExprCondPair,
                                  sp.core.relational.Relational, sp.logic.boolalg.BooleanTrue)


@cache
def _constant_value(expr: sp.Expr) -> float | None:
    """The value of a finite real constant expression, else None."""
    value = complex(expr.evalf(40))
    return value.real if value.imag == 0 and abs(value.real) != float("inf") else None


def check_whitelist(spec: FunctionSpec, lang: str, scene: str | None = None) -> None:
    """Raise UnsupportedFunction for the first node of ``spec`` that ``lang`` ('casadi' | 'c') does
    not print. Constant subexpressions are printed as one literal, so only their value must be a
    finite real number."""
    key = (lang, tuple(spec.out), tuple(e for _, e in spec.prelude))
    if key in _WHITELISTED:   # the same expressions are printed for CasADi, C double and C float
        return
    passed = _PASSED.setdefault(lang, set())
    allowed = _STRUCTURE + (_CASADI_ONLY if lang == "casadi" else ())
    where = f"scene {scene!r}, function {spec.name!r}" if scene else f"function {spec.name!r}"
    names = ", ".join(sorted(f.__name__ for f in WHITELIST))
    extra = ", Piecewise, relationals" if lang == "casadi" else ""
    stack = [*spec.out, *(e for _, e in spec.prelude)]
    seen: set = set()   # each distinct subtree once (a chain's factor of M is shared by every entry)
    while stack:
        node = stack.pop()
        if node in passed or node in seen:   # a subtree of an expression that passed (the Newton steps)
            continue
        seen.add(node)
        # a constant: no free symbols (``is_number`` walks a shared subtree at every occurrence)
        if isinstance(node, sp.Expr) and not node.is_Symbol and not symbols_in(node):
            if _constant_value(node) is None:
                raise UnsupportedFunction(f"{where}: the constant {node} is not a finite real number")
            continue
        if not (isinstance(node, allowed) or type(node) in WHITELIST):
            raise UnsupportedFunction(
                f"{where}: {type(node).__name__} ({node}) is not in the {lang} back end's whitelist "
                f"(allowed: Add, Mul, Pow, symbols, finite constants{extra}, {names}); rewrite the "
                "expression with these, or add the function to printers.WHITELIST with its CasADi and "
                "C99 names")
        stack.extend(node.args)
    passed.update(seen)
    _WHITELISTED.add(key)


#: (lang, outputs, prelude expressions) that passed ``check_whitelist`` (a failure is never remembered)
_WHITELISTED: set[tuple] = set()
#: lang -> every node of the expressions that passed ``check_whitelist`` for it
_PASSED: dict[str, set] = {}


@cache
def _cse(outputs: tuple[sp.Expr, ...]) -> tuple[tuple[tuple[sp.Symbol, sp.Expr], ...], tuple[sp.Expr, ...], int]:
    """``sp.cse`` of a function's outputs (temporaries w0, w1, ...) and its operation count, once per process
    for outputs printed by several back ends (CasADi, C double and C float print the same expressions)."""
    replacements, reduced = sp.cse(list(outputs), symbols=sp.numbered_symbols("w"), order="none")
    ops = sum(sp.count_ops(e) for _, e in replacements) + sum(sp.count_ops(e) for e in reduced)
    return tuple(replacements), tuple(reduced), int(ops)


def _ordered(statements: list[tuple[sp.Symbol, sp.Expr]]) -> list[tuple[sp.Symbol, sp.Expr]]:
    """The statements in an order where each comes after those it uses, otherwise as given (a stable
    topological sort: the CSE temporaries and the shared definitions each come in their own order)."""
    defined = {sym for sym, _ in statements}
    deps = [symbols_in(expr) & defined for _, expr in statements]
    done: set = set()
    out, pending = [], list(range(len(statements)))
    while pending:
        for pos, i in enumerate(pending):
            if deps[i] <= done:
                out.append(statements[i])
                done.add(statements[i][0])
                del pending[pos]
                break
        else:  # pragma: no cover - definitions never refer to themselves
            raise ValueError(f"circular definitions among {[str(statements[i][0]) for i in pending]}")
    return out


def _shared_cse(spec: FunctionSpec) -> tuple[list[tuple[sp.Symbol, sp.Expr]], tuple[sp.Expr, ...], int]:
    """One CSE over the shared definitions and the outputs: (statements in evaluation order, reduced outputs,
    operation count)."""
    shared = spec.shared
    replacements, reduced, ops = _cse((*(e for _, e in shared), *spec.out))
    statements = [*replacements, *zip((sym for sym, _ in shared), reduced[:len(shared)])]
    return _ordered(statements), reduced[len(shared):], ops


def _float_literal(value: sp.Expr) -> str:
    """The exact double as its shortest round-trip repr."""
    text = repr(float(value))
    return text if any(ch in text for ch in ".eninf") else text + ".0"


def _single_literal(value: float) -> str:
    """The nearest float as its shortest round-trip repr, with the suffix f (the compiler's parse of
    a float literal returns exactly that float)."""
    try:
        struct.pack("f", float(value))
    except OverflowError:
        raise UnsupportedFunction(f"the constant {float(value)!r} overflows float") from None
    text = float32_text(float(value))
    return (text if any(ch in text for ch in ".e") else text + ".0") + "f"


def _to_float32(value: float) -> float:
    return struct.unpack("f", struct.pack("f", value))[0]


def float32_text(value: float) -> str:
    """``str(numpy.float32(value))`` without numpy (its import was ~0.1 s of a cold ``generate``): the
    shortest decimal that reads back as the same float, positional for 1e-4 <= |x| < 1e6, else
    scientific with a signed exponent of at least two digits (tests/codegen/test_float_literals.py
    compares the two on edges and random values)."""
    f = _to_float32(value)
    if math.isnan(f):
        return "nan"
    if math.isinf(f):
        return "inf" if f > 0 else "-inf"
    if f == 0:
        return "-0.0" if math.copysign(1.0, f) < 0 else "0.0"
    for digits in range(1, 10):   # the nearest decimal of that many digits is the one that can read back
        text = f"{f:.{digits - 1}e}"
        if _to_float32(float(text)) == f:
            break
    mantissa, exponent = text.split("e")
    sign = "-" if mantissa.startswith("-") else ""
    figures = mantissa.lstrip("-").replace(".", "").rstrip("0") or "0"
    power = int(exponent)
    if not 1e-4 <= abs(f) < 1e6:
        body = figures[0] + ("." + figures[1:] if len(figures) > 1 else "")
        return f"{sign}{body}e{'-' if power < 0 else '+'}{abs(power):02d}"
    if power < 0:
        return f"{sign}0.{'0' * (-power - 1)}{figures}"
    whole, frac = figures[:power + 1].ljust(power + 1, "0"), figures[power + 1:]
    return f"{sign}{whole}.{frac or '0'}"


class _Shared:
    """Rules common to both printers: symbol names from a map, exact float literals, small powers
    as products, sqrt for 1/2, reciprocal for -1."""

    names: dict[sp.Symbol, str]
    lang: int  # 0: CasADi, 1: C

    def _literal(self, value) -> str:
        return _float_literal(value)

    def _math(self, name: str) -> str:
        return name

    def _print(self, expr, **kwargs):
        # a constant subexpression (log(10), sqrt(2), ...) is one exact literal, never a macro
        if isinstance(expr, sp.Expr) and expr.is_number and not expr.is_Atom:
            value = _constant_value(expr)
            if value is None:
                raise UnsupportedFunction(f"the constant {expr} is not a finite real number")
            text = self._literal(value)
            return f"({text})" if value < 0 else text
        # the whitelist's names, not the base printer's own per-function methods
        if type(expr) in WHITELIST:
            return self._print_Function(expr)
        return super()._print(expr, **kwargs)

    def _print_Symbol(self, expr):
        try:
            return self.names[expr]
        except KeyError:
            raise ValueError(f"symbol {expr} has no argument slot") from None

    def _print_Float(self, expr):
        return self._literal(expr)

    def _print_Rational(self, expr):
        return self._literal(expr)

    def _print_Integer(self, expr):
        return self._literal(expr)

    def _print_Pi(self, expr):
        return self._literal(sp.pi)

    def _print_Exp1(self, expr):
        return self._literal(sp.E)

    def _print_Pow(self, expr, rational=False):
        base, e = expr.base, expr.exp
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Pow"])
        sqrt = self._math(("ca.sqrt", "sqrt")[self.lang])
        one = self._literal(1)
        if e == sp.Rational(1, 2):
            return f"{sqrt}({self._print(base)})"
        if e == -sp.Rational(1, 2):
            return f"{one}/{sqrt}({self._print(base)})"
        if e.is_Integer and 2 <= abs(int(e)) <= 4:
            prod = "*".join([b] * abs(int(e)))
            return f"({prod})" if e > 0 else f"{one}/({prod})"
        if e == -1:
            return f"{one}/{b}"
        power = self._math(("ca.power", "pow")[self.lang])
        return f"{power}({self._print(base)}, {self._print(e)})"

    def _print_Function(self, expr):
        names = WHITELIST.get(type(expr))
        if names is None:
            raise UnsupportedFunction(f"{type(expr).__name__} is not in the printers' whitelist")
        return f"{self._math(names[self.lang])}({', '.join(self._print(a) for a in expr.args)})"


class CasadiPrinter(_Shared, StrPrinter):
    lang = 0

    def __init__(self, names: dict[sp.Symbol, str]):
        super().__init__({"order": "none"})
        self.names = names

    def _print_Piecewise(self, expr):
        *pieces, (last, cond) = expr.args
        if cond != sp.true:
            raise UnsupportedFunction("Piecewise without a final True branch")
        out = self._print(last)
        for value, condition in reversed(pieces):
            out = f"ca.if_else({self._print(condition)}, {self._print(value)}, {out})"
        return out

    def _print_Relational(self, expr):
        return f"({self._print(expr.lhs)} {expr.rel_op} {self._print(expr.rhs)})"


class CPrinter(_Shared, C99CodePrinter):
    lang = 1

    def __init__(self, names: dict[sp.Symbol, str], backend: CBackend = DOUBLE):
        super().__init__({"order": "none"})
        self.names = names
        self.backend = backend

    def _literal(self, value) -> str:
        return _single_literal(value) if self.backend.single else _float_literal(value)

    def _math(self, name: str) -> str:
        return name + self.backend.math_suffix

    def _print_Piecewise(self, expr):
        raise UnsupportedFunction("Piecewise is not emitted to C")


#: (lang, C back end, expression, its symbols' printed names) -> the printed definition
_PRINTED: dict[tuple, str] = {}


@dataclass(frozen=True)
class PrintedFunction:
    """A function ready for a template: CSE temporaries and outputs as printed strings."""

    spec: FunctionSpec
    temporaries: tuple[tuple[str, str], ...]  # (name, expression)
    outputs: tuple[str, ...]  # one per output entry
    operations: int  # count_ops of the CSE'd form


def print_function(spec: FunctionSpec, lang: str, scene: str | None = None,
                   c_backend: CBackend | None = None) -> PrintedFunction:
    """Check the whitelist, CSE the outputs and print them for 'casadi' or 'c' (with ``c_backend``'s
    scalar type; default double)."""
    check_whitelist(spec, lang, scene)
    names: dict[sp.Symbol, str] = {}
    for arg in spec.args:
        for i, sym in enumerate(arg.symbols):
            names[sym] = f"{arg.name}[{i}]"
    if spec.shared:
        replacements, reduced, ops = _shared_cse(spec)
    else:
        replacements, reduced, ops = _cse(tuple(spec.out))
    printer = CasadiPrinter(names) if lang == "casadi" else CPrinter(names, c_backend or DOUBLE)
    printed_temps = []
    backend = None if lang == "casadi" else (c_backend or DOUBLE)
    for sym, expr in spec.verbatim:
        # a definition's text depends on the back end and on the names of its symbols only: the same Newton
        # steps of xi(chi) open every function of a scene with chi free
        key = (lang, backend, expr, tuple(sorted((names.get(x, ""), x.name) for x in symbols_in(expr))))
        text = _PRINTED.get(key)
        if text is None:
            text = _PRINTED[key] = printer.doprint(expr)
        printed_temps.append((sym.name, text))
        names[sym] = sym.name
    for sym, expr in replacements:
        printed_temps.append((str(sym), printer.doprint(expr)))
        names[sym] = str(sym)
    outputs = tuple(printer.doprint(e) for e in reduced)
    return PrintedFunction(spec, tuple(printed_temps), outputs, ops)
