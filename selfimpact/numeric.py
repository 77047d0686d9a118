"""Small numerical helpers shared by ``derive`` and ``runtime`` (pure Python, no dependencies)."""

from __future__ import annotations

from collections.abc import Callable


def bisect_decreasing(f: Callable[[float], float], target: float, lo: float = 0.0,
                      hi: float = 1.0, rel_tol: float = 1e-15, max_iter: int = 400) -> float:
    """x >= lo with f(x) = target for a strictly decreasing f (f(lo) >= target).

    The upper bracket is doubled until f(hi) < target, then bisected to a relative width of rel_tol.
    """
    while f(hi) >= target:
        lo, hi = hi, 2 * hi
        if hi > 1e300:
            raise ValueError(f"no solution of f(x) = {target!r} below x = 1e300")
    for _ in range(max_iter):
        mid = 0.5 * (lo + hi)
        if f(mid) >= target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= rel_tol * hi:
            break
    return 0.5 * (lo + hi)
