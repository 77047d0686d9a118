"""Small numerical helpers shared by ``derive`` and ``runtime`` (pure Python, no dependencies)."""

from __future__ import annotations

import math
from collections.abc import Callable


def is_real(value) -> bool:
    """A real number of Python or numpy (int, float, numpy integer or floating), never a bool."""
    import numbers

    return isinstance(value, numbers.Real) and not isinstance(value, bool) and type(value).__name__ != "bool_"


def finite(value) -> float | None:
    """``value`` as a finite float, or None: not a real number (``is_real``), nan, inf, or an int too large for a
    float (10**400 would raise OverflowError in float())."""
    if not is_real(value):
        return None
    try:
        out = float(value)
    except OverflowError:
        return None
    return out if math.isfinite(out) else None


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


#: max over x > 0 of x (1 - tanh x) / 2: the leak k |delta| U(delta) across an open gap is at most
#: LEAK * k / r (at delta ~ -0.64 / r)
LEAK = 0.139
ULP_RANGE = 1e13    # above this r the switch is narrower than ~50 ulps of an O(1) angle


def contact_checks(k: float, r: float, inertia: float, gravity_torque: float, adhesion_cut: bool,
                   v_ref: float = 1.0) -> list[tuple[str, str, float]]:
    """Traps of the smooth contact for (k, r): (severity 'refuse' | 'warn', message, suggested r).

    - the switch must be sharp on the impact's scale: r v / omega0 >> 1 (omega0 = sqrt(k / I)); below ~1 it
      sits near 1/2 through the contact, halving k and c and changing chi (NUMERICS trap 3);
    - without the adhesion cut the switch's tail leaks an adhesive torque up to LEAK k / r across an open gap;
      above the gravity torque it glues the links together;
    - r above ULP_RANGE makes the switch narrower than the resolution of theta2 - theta1: a step in double
      precision, i.e. an effectively discontinuous right-hand side.
    """
    out = []
    omega0 = math.sqrt(k / inertia)
    ratio = r * v_ref / omega0
    suggest = 100 * omega0 / v_ref
    if ratio < 0.1:
        out.append(("refuse", f"r = {r:g} is far too soft for k = {k:g} N m/rad: r v / omega0 = {ratio:.3g} at "
                    f"v = {v_ref:g} rad/s (omega0 = {omega0:.3g} rad/s), so the switch stays near 1/2 through an "
                    f"impact and k, c and chi change; use r >= {suggest:.2g}", suggest))
    elif ratio < 10:
        out.append(("warn", f"r = {r:g} is soft for k = {k:g} N m/rad: r v / omega0 = {ratio:.3g} at v = {v_ref:g} "
                    f"rad/s; impacts slower than {10 * omega0 / r:.3g} rad/s get a smeared switch and a changed "
                    f"restitution; r >= {suggest:.2g} avoids it", suggest))
    leak = LEAK * k / r
    if not adhesion_cut and leak > 0.1 * gravity_torque:
        sugg = LEAK * k / (0.01 * gravity_torque)
        out.append(("warn", f"without the adhesion cut the switch leaks an adhesive torque up to {leak:.3g} N m "
                    f"across an open gap (gravity torque {gravity_torque:.3g} N m): the links can be glued "
                    f"together; keep adhesion_cut = true or use r >= {sugg:.2g}", sugg))
    if r > ULP_RANGE:
        out.append(("warn", f"r = {r:g} makes the switch narrower than ~50 ulps of an O(1) angle: in double "
                    "precision it is a step, and the right-hand side is effectively discontinuous", ULP_RANGE))
    return out


#: a pivot of the aligned mass matrix's LDL^T below this fraction of its diagonal is a singular mass matrix
#: (``derive.geometry.Chain.check_regular``, and the engine's check of a free geometry's settings)
SINGULAR = 1e-12


def ldl(a) -> tuple[list[list[float]], list[float]]:
    """The LDL^T factors of a symmetric matrix in numbers: (L below the diagonal, the pivots D), stopped at the
    first pivot that is not > 0 (then fewer than n pivots: the matrix is not positive definite)."""
    n = len(a)
    lower = [[0.0] * n for _ in range(n)]
    pivots: list[float] = []
    for j in range(n):
        dj = a[j][j] - math.fsum(lower[j][k] ** 2 * pivots[k] for k in range(j))
        if not dj > 0:
            break
        pivots.append(dj)
        for i in range(j + 1, n):
            lower[i][j] = (a[i][j] - math.fsum(lower[i][k] * lower[j][k] * pivots[k] for k in range(j))) / dj
    return lower, pivots


def first_moment(mass, length, com, joint: int):
    """sum_{k >= joint} m_k (l_joint + ... + l_(k-1) + d_k): the first moment of mass of the links distal to a
    joint with the links aligned [kg m], in numbers or SymPy symbols (times g: the largest gravity torque about
    the joint)."""
    total, arm = 0, 0
    for k in range(joint, len(mass)):
        total += mass[k] * (arm + com[k])
        arm += length[k]
    return total
