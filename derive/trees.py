"""Fast questions and rewrites on SymPy trees, memoised per distinct subtree (every stage asks them of the same
trees): the free symbols of a tree, and ``subs`` of symbols by values on trees of plain node types.
"""

from __future__ import annotations

import sympy as sp
from sympy.core.sorting import _nodes, default_sort_key, ordered


def subs_present(expr: sp.Expr | sp.Matrix, mapping: dict) -> sp.Expr | sp.Matrix:
    """``expr.subs(mapping)`` for a mapping of symbols to values that contain none of its symbols, exactly,
    but faster: only the pairs whose symbol occurs in ``expr`` (a pair whose symbol is absent changes
    nothing, and ``subs`` keeps the remaining pairs in its own order), and on an expression of the node
    types in ``_PLAIN`` each pair replaced by ``_replace`` (memoised across calls) instead of ``_subs``."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: subs_present(e, mapping))
    present = symbols_in(expr)
    used = {sym: v for sym, v in mapping.items() if sym in present}
    if not used:
        return expr
    if not _plain(expr):
        return expr.subs(used)
    for old in ordered(used, default=False, keys=(lambda x: -_nodes(x), default_sort_key)):  # subs's order
        expr = _replace(expr, old, sp.sympify(used[old]), _REPLACED.setdefault((old, used[old]), {}))
    return expr


def subs_one(expr: sp.Expr, old: sp.Symbol, new: sp.Expr) -> sp.Expr:
    """``expr.subs(old, new)``, by ``_replace`` on a ``_PLAIN`` tree, unchanged where ``old`` does not occur."""
    if old not in symbols_in(expr):
        return expr
    if not _plain(expr):
        return expr.subs(old, new)
    return _replace(expr, old, new, _REPLACED.setdefault((old, new), {}))


#: node types whose ``_subs`` of a symbol by a value is the plain rebuild ``func(*args)`` from the arguments
#: with the symbol replaced (their ``_eval_subs`` returns None for a symbol, or, Pow with the symbol as its
#: base, new**exp; numbers and symbols are leaves)
_PLAIN = frozenset({sp.Add, sp.Mul, sp.Pow, sp.sin, sp.cos, sp.tan, sp.tanh, sp.exp})
#: (symbol, value) -> {node: node with the symbol replaced}, shared by every function of every scene
_REPLACED: dict[tuple, dict] = {}
#: node -> whether every node of its tree is of a ``_PLAIN`` type, a symbol or a number
_PLAIN_TREES: dict[sp.Basic, bool] = {}
#: node of a plain tree -> its free symbols
_SYMBOLS: dict[sp.Basic, frozenset] = {}


def symbols_in(expr: sp.Basic | sp.MatrixBase) -> frozenset:
    """``expr.free_symbols`` (of every entry of a matrix), each distinct subtree of a plain tree walked once
    (``free_symbols`` walks a shared subtree at every occurrence, and is asked of the same trees by every
    stage: ~0.05 s of a cold ``generate``)."""
    if isinstance(expr, sp.MatrixBase):
        return frozenset().union(*(symbols_in(e) for e in expr))
    if not _plain(expr):
        return frozenset(expr.free_symbols)
    return _symbols(expr)


def _symbols(node: sp.Basic) -> frozenset:
    done = _SYMBOLS.get(node)
    if done is None:
        if not node.args:
            done = frozenset((node,)) if isinstance(node, sp.Symbol) else frozenset()
        else:
            done = frozenset().union(*(_symbols(a) for a in node.args))
        _SYMBOLS[node] = done
    return done


def _plain(node: sp.Basic) -> bool:
    """Every node of the tree is of a ``_PLAIN`` type, a symbol or a number; each distinct subtree judged once
    (a preorder traversal visits a shared subtree at every occurrence: ~0.05 s of a cold ``generate``)."""
    done = _PLAIN_TREES.get(node)
    if done is None:
        done = _PLAIN_TREES[node] = (isinstance(node, (sp.Symbol, sp.Number)) if not node.args else
                                     type(node) in _PLAIN and all(_plain(a) for a in node.args))
    return done


def _replace(node: sp.Basic, old: sp.Symbol, new: sp.Basic, memo: dict) -> sp.Basic:
    """``node._subs(old, new)`` on a ``_PLAIN`` tree: the node rebuilt from its replaced arguments where any
    changed, each distinct subtree once (``_subs`` compares every argument's whole subtree with the old one
    to find out whether it changed: quadratic in the depth, ~0.5 s per scene)."""
    done = memo.get(node)
    if done is not None:
        return done
    if node == old:
        out = new
    elif not node.args:
        out = node
    else:
        args = [_replace(a, old, new, memo) for a in node.args]
        out = node.func(*args) if any(a is not b for a, b in zip(args, node.args)) else node
    memo[node] = out
    return out
