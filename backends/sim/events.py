"""Guaranteed first crossings of constraint functions along an exact affine solution.

Along z(t) = e^{Mt} z0 every affine constraint g(t) = w . z(t) is an exponential
polynomial.  On a scan interval [0, h] the simulator represents it by its Taylor polynomial
of degree K = 20, sum_j c_j s^j with c_j = w . M^j z0 / j!, plus a rigorous bound on the
truncated tail (engine.AffineFlow._trunc; in balanced coordinates B = D^-1 M D):

    |g(s) - sum_{j<=K} c_j s^j| <= ||w D||_1 ||D^-1 z0||_inf ||B^(K+1)|| h^(K+1) / (K+1)! / (1 - ||B|| h / (K+2)),

which the choice of h keeps below 1e-17 relative: the polynomial *is* the function, to
rounding error.

`first_root` finds the first s where such a function p(s) <= 0, given p(lo) > 0, and never
misses one (even a dip in and out between any two sample points).  It keeps a stack of
intervals, leftmost first, and on each [a, b] re-expands the polynomial at a (a Taylor
shift, exact) and bounds it with its quadratic part plus |tail|:

    p(a + s) >= q0 + min_{[0,d]} (q1 s + q2 s^2) - sum_{j>=3} |q_j| d^j - trunc,

and likewise bounds p' on [a, b].  An interval whose lower bound is positive has no root and
is dropped; one on which p' < 0 has exactly one root iff p(b) <= 0, found by safeguarded Newton
steps (to 1e-14 s, returning the bracket's end where p <= 0 holds); one on which p' > 0
has none; any other is halved.  The bounds shrink like d^3, so subdivision stops after a few
levels except at a tangency, where it stops at d = 1e-11 s (a dip that short is at most
~1e-22 deep: far below the 1e-9 tolerance every constraint is tested with).

A row with no tail and degree <= 2 (a kinematic chain in a location whose flow is nilpotent)
is decided from its values at the ends and the vertex and solved in closed form, with the same
guarantee (`_first_root_quadratic`); what the values cannot decide goes to the search above.
"""

from __future__ import annotations

import math

import numpy as np

K = 20
_J = np.arange(K + 1)
_JF = _J.astype(float)
_BIN = np.array([[math.comb(j, k) for j in range(K + 1)] for k in range(K + 1)], dtype=float)
_EXP = np.maximum(_J[None, :] - _J[:, None], 0)
_UPPER = _J[None, :] >= _J[:, None]
_BINU = np.where(_UPPER, _BIN, 0.0)  # C(j, k) for j >= k
FACT = np.array([math.factorial(j) for j in range(K + 1)], dtype=float)
T_MIN = 1e-11   # the time resolution of subdivision
XTOL = 1e-14    # tolerance on a root (s)
_RTOL = 4 * np.finfo(float).eps


def horner(c, s: float) -> float:
    r = 0.0
    for x in reversed(c):
        r = r * s + x
    return r


def shift(c: np.ndarray, a: float) -> np.ndarray:
    """Coefficients of p(a + s) from those of p(s)."""
    if a == 0.0:
        return c
    if 1e-12 < abs(a) < 1e12:  # a^j neither underflows nor overflows: three small numpy calls
        ap = a ** _J
        return (_BINU @ (ap * c)) / ap  # q_k = a^-k sum_j C(j, k) a^j c_j
    return (_BINU * (a ** _J)[_EXP]) @ c  # q_k = sum_j C(j, k) a^(j-k) c_j


def _quad_min(q1: float, q2: float, d: float) -> float:
    lo = min(0.0, q1 * d + q2 * d * d)
    if q2 > 0.0:
        s = -q1 / (2.0 * q2)
        if 0.0 < s < d:
            lo = min(lo, -q1 * q1 / (4.0 * q2))
    return lo


def bounds(q: np.ndarray | list, d: float, trunc: float, dtrunc: float) -> tuple[float, float, float]:
    """(lower bound of p, lower and upper bounds of p') on [0, d] for p(s) = sum q_j s^j (+- trunc)."""
    ql = q.tolist() if isinstance(q, np.ndarray) else q  # plain floats: cheaper than numpy calls here
    if len(ql) < 3:
        ql = ql + [0.0] * (3 - len(ql))
    tail, dtail = trunc, dtrunc
    dj = d * d       # d^(j-1)
    for j in range(3, len(ql)):
        a = abs(ql[j])
        dtail += j * a * dj   # j |q_j| d^(j-1)
        dj *= d
        tail += a * dj        # |q_j| d^j
    q0, q1, q2 = ql[0], ql[1], ql[2]
    lb = q0 + _quad_min(q1, q2, d) - tail
    e = q1 + 2.0 * q2 * d
    return lb, min(q1, e) - dtail, max(q1, e) + dtail


def lower_bounds(C: np.ndarray, h: float, trunc: np.ndarray) -> np.ndarray:
    """Vectorised lower bounds on [0, h] of every row of C (rows are coefficient vectors)."""
    return lower_bounds_and_tails(C, h, trunc)[0]


def lower_bounds_and_tails(C: np.ndarray, h: float, trunc: np.ndarray,
                           hp: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """`lower_bounds` and each row's cubic tail sum_{j>=3} |c_j| h^j (see `scaled_lower_bound`).
    `hp`: h^j for j = 3..K, when the caller has it."""
    cubic = np.abs(C[:, 3:]) @ (h ** _JF[3:] if hp is None else hp)
    return C[:, 0] + _quad_lower(C, h) - cubic - trunc, cubic


def scaled_lower_bounds(C: np.ndarray, d: float, h: float, cubic: np.ndarray, trunc: np.ndarray) -> np.ndarray:
    """Lower bounds of every row of C on [0, d] from its cubic tail on [0, h] (d <= h), as in
    `scaled_lower_bound` but with min(0, q1 d) + min(0, q2 d^2) for the quadratic part: looser
    by at most q2 d^2 where the parabola turns inside, little on the short intervals this serves,
    and half the numpy calls."""
    return (C[:, 0] + np.minimum(C[:, 1] * d, 0.0) + np.minimum(C[:, 2] * (d * d), 0.0)
            - cubic * ((d / h) ** 3) - trunc)


def _quad_lower(C: np.ndarray, d: float) -> np.ndarray:
    """min over [0, d] of q1 s + q2 s^2 for every row (q1, q2: columns 1 and 2 of C)."""
    q1, q2 = C[:, 1], C[:, 2]
    dd = d * d
    e = q1 * d + q2 * dd
    lo = np.minimum(e, 0.0)
    # the vertex of q1 s + q2 s^2 inside (0, d), a minimum: q1 < 0 < q1 + 2 q2 d (so q2 > 0);
    # elsewhere 0, which changes nothing (lo <= 0)
    inside = (q1 < 0.0) & (e > -q2 * dd)
    vertex = np.divide(q1 * q1, -4.0 * q2, out=np.zeros_like(q1), where=inside)
    return np.minimum(lo, vertex, out=lo)


def scaled_lower_bound(q0: float, q1: float, q2: float, d: float, cubic: float, trunc: float) -> float:
    """A lower bound on [0, d] from the cubic tail on a longer [0, h] (`cubic` = that tail times
    (d/h)^3): sum_{j>=3} |c_j| d^j <= (d/h)^3 sum_{j>=3} |c_j| h^j.  O(1), looser than `lower_bound`."""
    return q0 + _quad_min(q1, q2, d) - cubic - trunc


def lower_bounds_many(C: np.ndarray, h: np.ndarray, trunc: np.ndarray) -> np.ndarray:
    """`lower_bounds` for several runs: C is (runs, rows, K+1), h (runs,), trunc (runs, rows)."""
    return lower_bounds_many_and_tails(C, h, trunc)[0]


def lower_bounds_many_and_tails(C: np.ndarray, h: np.ndarray, trunc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`lower_bounds_many` and the cubic tails (runs, rows), as in `lower_bounds_and_tails`."""
    hh = h[:, None]
    hp = hh ** _JF[3:]
    cubic = np.einsum("arj,aj->ar", np.abs(C[:, :, 3:]), hp)
    tail = cubic + trunc
    q1, q2 = C[:, :, 1], C[:, :, 2]
    lo = np.minimum(0.0, q1 * hh + q2 * hh * hh)
    inside = (q2 > 0.0) & (q1 < 0.0) & (-q1 < 2.0 * q2 * hh)
    if inside.any():
        q2s = np.where(inside, q2, 1.0)
        lo = np.where(inside, np.minimum(lo, -q1 * q1 / (4.0 * q2s)), lo)
    return C[:, :, 0] + lo - tail, cubic


def trim(cl: list) -> list:
    """The coefficients without trailing zeros: a row over a kinematic chain (x' = v, v' = a, with a
    constant) is an exact low-degree polynomial, and its searches should cost accordingly."""
    n = len(cl)
    while n > 1 and cl[n - 1] == 0.0:
        n -= 1
    return cl if n == len(cl) else cl[:n]


def _shift_short(cl: list, a: float) -> list:
    """`shift` of a short coefficient list in plain floats (repeated synthetic division)."""
    q = list(cl)
    n = len(q)
    for i in range(n - 1):
        for j in range(n - 2, i - 1, -1):
            q[j] += a * q[j + 1]
    return q


def first_root(c: np.ndarray, lo: float, hi: float, trunc: float, dtrunc: float,
               cl: list | None = None) -> float | None:
    """First s in (lo, hi] with p(s) <= 0, where p(lo) > 0; None if there is none.
    `cl`: trim(c.tolist()), when the caller has it."""
    if cl is None:
        cl = trim(c.tolist())
    if len(cl) <= 3 and trunc == 0.0 and dtrunc == 0.0:  # an exact line or parabola (a kinematic row)
        r = _first_root_quadratic(cl, lo, hi)
        if r is not _UNSURE:
            return r
    short = len(cl) <= 6
    stack = [(lo, hi, False)]  # (a, b, p(b) <= 0 is known)
    while stack:
        a, b, sure = stack.pop()
        d = b - a
        q = _shift_short(cl, a) if short else shift(c, a)
        lb, dlo, dhi = bounds(q, d, trunc, dtrunc)
        if lb > 0.0 or dlo > 0.0:
            if sure:  # rounding: the bound misses a root at b itself (p(b) == 0), which the evaluation saw
                return b
            continue  # positive throughout, or increasing from a positive value
        if dhi < 0.0:  # decreasing: one root iff p(b) <= 0
            pb = horner(cl, b)
            if pb <= 0.0:
                return _refine(cl, a, b, float(q[0]), pb)
            continue
        if d <= T_MIN:
            if horner(cl, b) <= 0.0:
                return b
            continue  # a tangency: no crossing deeper than the bound's slack
        m = 0.5 * (a + b)
        if horner(cl, m) <= 0.0:
            stack.append((a, m, True))  # a root lies in (a, m]
        else:
            stack.append((m, b, sure))
            stack.append((a, m, False))
    return None


_UNSURE = object()  # the closed form cannot decide: search as for any polynomial
_BRACKET = 1e-10    # relative half-width of the bracket put around the closed form's root
_MARGIN = 1e-12     # relative: a parabola's vertex value this close to 0 is left to the general search


def _first_root_quadratic(cl: list, lo: float, hi: float):
    """`first_root` of an exact c0 + c1 s + c2 s^2 (no tail), or _UNSURE.

    Whether there is a crossing follows from values, not from computed roots: a line or a
    parabola opening downwards that is positive at both ends is positive between them; one
    opening upwards is lowest at its vertex, which is checked when it lies inside (a dip).  With
    p(hi) <= 0 the first crossing is the smaller root when p opens upwards (p(lo) > 0 puts lo left
    of both roots) and the larger one when it opens downwards (lo lies between them).  That root
    is bracketed by +-_BRACKET (relative) and the bracket checked, p > 0 at its left end and
    p <= 0 at its right end, which by the same argument leaves no earlier crossing whatever the
    root's rounding; then it is refined as any other (so results agree to XTOL).  The same holds
    for a dip below 0 between two positive ends (the vertex lies inside and below 0)."""
    c0 = cl[0]
    c1 = cl[1] if len(cl) > 1 else 0.0
    c2 = cl[2] if len(cl) > 2 else 0.0
    if not horner(cl, lo) > 0.0:
        return _UNSURE
    if horner(cl, hi) > 0.0:
        if c2 <= 0.0:
            return None
        v = -c1 / (2.0 * c2)
        if not lo < v < hi:
            return None  # monotone on [lo, hi]
        pv, scale = horner(cl, v), abs(c0) + abs(c1 * v) + abs(c2 * v * v)
        if pv > _MARGIN * scale:
            return None  # the dip stays clear of 0
        if pv >= -_MARGIN * scale:
            return _UNSURE  # a dip to about 0
        # a dip below 0 between the ends: its first root, as below
    if c2 == 0.0:
        if not c1 < 0.0:
            return _UNSURE
        r = -c0 / c1
    else:
        disc = c1 * c1 - 4.0 * c2 * c0
        if not disc > 0.0:
            return _UNSURE
        q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
        if q == 0.0:
            return _UNSURE
        r1, r2 = sorted((q / c2, c0 / q))
        r = r1 if c2 > 0.0 else r2
    delta = _BRACKET * max(1.0, abs(r))
    a, b = max(lo, r - delta), min(hi, r + delta)
    if not a < b:
        return _UNSURE
    pa, pb = horner(cl, a), horner(cl, b)
    if not (pa > 0.0 and pb <= 0.0):
        return _UNSURE
    return _refine(cl, a, b, pa, pb)


def _refine(cl: list, a: float, b: float, pa: float, pb: float) -> float:
    """The root in [a, b] of p, decreasing there with pa = p(a) > 0 >= pb = p(b), to XTOL: the right
    end of a bracket narrowed by safeguarded Newton steps (a bisection whenever a step leaves it),
    so the returned point has p <= 0.  Plain floats: cheaper than scipy's brentq on 21 coefficients."""
    lo, hi = a, b
    x = a + (b - a) * pa / (pa - pb) if pa > pb else 0.5 * (a + b)  # the secant first
    for _ in range(200):
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        p, dp = _horner2(cl, x)
        if p > 0.0:
            lo = x
        else:
            hi = x
        tol = XTOL + _RTOL * abs(hi)
        if hi - lo <= tol or not lo < 0.5 * (lo + hi) < hi:
            break
        step = -p / dp if dp < 0.0 else math.nan
        if not abs(step) < hi - lo:
            x = 0.5 * (lo + hi)
        elif abs(step) < 0.5 * tol:  # converged: step just across the root, so the bracket closes
            x = x + (0.5 * tol if p > 0.0 else -0.5 * tol)
        else:
            x = x + step
    return hi


def _horner2(cl: list, s: float) -> tuple[float, float]:
    """p(s) and p'(s)."""
    p = dp = 0.0
    for c in reversed(cl):
        dp = dp * s + p
        p = p * s + c
    return p, dp


def first_all(C: np.ndarray, lo: float, hi: float, trunc: np.ndarray, dtrunc: np.ndarray,
              slack: np.ndarray | None = None, order: list[int] | None = None,
              first_by: list[float] | None = None) -> float | None:
    """First s in [lo, hi] where every row holds (a conjunction becomes true).

    A row holds where p_i <= slack_i and is waited for until p_i <= 0.  Before the latest
    first root of the rows that do not hold yet, that row is still positive, so nothing
    earlier can satisfy the conjunction; from there, check and repeat.  `order`: the order in
    which rows are searched (any order gives the same result; a good one gives it sooner), or
    `first_by`: a value per row, the rows with larger values searched first (only the rows that
    need a search are sorted)."""
    rows = C.tolist()
    trimmed: dict[int, list] = {}  # only the rows searched need trimming

    def row(i: int) -> list:
        got = trimmed.get(i)
        if got is None:
            got = trimmed[i] = trim(rows[i])
        return got

    slack = [0.0] * len(rows) if slack is None else slack
    s = lo
    while True:
        # the value of every row at s: at 0 it is the constant term; elsewhere one matrix-vector
        # product beats a Horner loop per row
        vals = [r[0] for r in rows] if s == 0.0 else (C @ (s ** _JF)).tolist()
        unsat = [i for i in (order or range(len(rows))) if vals[i] > slack[i]]
        if first_by is not None and len(unsat) > 1:
            unsat.sort(key=first_by.__getitem__, reverse=True)
        if not unsat:
            return s
        # nothing before `latest` satisfies the conjunction, so each further row is searched from
        # there (and not at all if it holds there)
        latest = s
        for i in unsat:
            if latest > s and horner(row(i), latest) <= slack[i]:
                continue
            r = first_root(C[i], latest, hi, float(trunc[i]), float(dtrunc[i]), row(i))
            if r is None:
                return None
            latest = r
        s = latest
