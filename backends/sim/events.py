"""Guaranteed first crossings of constraint functions along an exact affine solution.

Along z(t) = e^{Mt} z0 every affine constraint g(t) = w . z(t) is an exponential
polynomial.  On a scan interval [0, h] the simulator represents it by its Taylor polynomial
of degree K (engine.K = 20; here the coefficient arrays' length says it), sum_j c_j s^j with
c_j = w . M^j z0 / j!, plus a rigorous bound on the truncated tail (`_tail_factors`; in
balanced coordinates B = D^-1 M D):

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
guarantee (`_quadratic`); what the values cannot decide goes to the search above.

`scan` decides a whole scan interval: given the watches' stacked rows (an "all" watch fires
when every row holds, an "any" watch when one does), the first firing time and the watches
that fire then.

`flow_scan` is engine.AffineFlow.advance's loop over scan intervals: the rows' coefficients and
bounds, `scan`, the grid samples and the step to the next interval.

All of it is scalar code on a few rows of 21 coefficients, where a Python or numpy call costs
more than the arithmetic, so it is compiled with numba, cached on disk (the first use after a
change compiles it, in a few seconds).  It lives in one file because numba invalidates a
cached function only when its own file changes, not when a function it calls in another file
does.  From Python: `first_root`, `first_all` (None for "no crossing") and `flow_scan`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

T_MIN = 1e-11   # the time resolution of subdivision
XTOL = 1e-14    # tolerance on a root (s)
_RTOL = 4 * np.finfo(float).eps
SIMULTANEOUS = 1e-9  # s: watches firing this close together fire together
_DEPTH = 256    # interval stack: one level per halving, >= log2(1e6 s / T_MIN) = 57 levels
_BRACKET = 1e-10    # relative half-width of the bracket put around the closed form's root
_MARGIN = 1e-12     # relative: a parabola's vertex value this close to 0 is left to the general search

_jit = njit(cache=True, nogil=True)


# --- compiled ------------------------------------------------------------------------------

@_jit
def degree_len(c) -> int:
    """The number of coefficients without trailing zeros: a row over a kinematic chain (x' = v,
    v' = a, with a constant) is an exact low-degree polynomial, and its searches cost accordingly."""
    n = c.shape[0]
    while n > 1 and c[n - 1] == 0.0:
        n -= 1
    return n


@_jit
def horner(c, n: int, s: float) -> float:
    """p(s) from the first n coefficients."""
    r = 0.0
    for j in range(n - 1, -1, -1):
        r = r * s + c[j]
    return r


@_jit
def _horner2(c, n: int, s: float):
    """p(s) and p'(s)."""
    p = dp = 0.0
    for j in range(n - 1, -1, -1):
        dp = dp * s + p
        p = p * s + c[j]
    return p, dp


@_jit
def shift(c, n: int, a: float, q) -> None:
    """q[:n] = the coefficients of p(a + s) from those of p(s) (repeated synthetic division)."""
    for j in range(n):
        q[j] = c[j]
    if a == 0.0:
        return
    for i in range(n - 1):
        for j in range(n - 2, i - 1, -1):
            q[j] += a * q[j + 1]


@_jit
def _quad_min(q1: float, q2: float, d: float) -> float:
    lo = min(0.0, q1 * d + q2 * d * d)
    if q2 > 0.0:
        s = -q1 / (2.0 * q2)
        if 0.0 < s < d:
            lo = min(lo, -q1 * q1 / (4.0 * q2))
    return lo


@_jit
def bounds(q, n: int, d: float, trunc: float, dtrunc: float):
    """(lower bound of p, lower and upper bounds of p') on [0, d] for p(s) = sum_{j<n} q_j s^j (+- trunc)."""
    tail, dtail = trunc, dtrunc
    dj = d * d       # d^(j-1)
    for j in range(3, n):
        a = abs(q[j])
        dtail += j * a * dj   # j |q_j| d^(j-1)
        dj *= d
        tail += a * dj        # |q_j| d^j
    q0 = q[0]
    q1 = q[1] if n > 1 else 0.0
    q2 = q[2] if n > 2 else 0.0
    lb = q0 + _quad_min(q1, q2, d) - tail
    e = q1 + 2.0 * q2 * d
    return lb, min(q1, e) - dtail, max(q1, e) + dtail


@_jit
def scaled_lower_bound(q0: float, q1: float, q2: float, d: float, cubic: float, trunc: float) -> float:
    """A lower bound on [0, d] from the cubic tail on a longer [0, h] (`cubic` = that tail times
    (d/h)^3): sum_{j>=3} |c_j| d^j <= (d/h)^3 sum_{j>=3} |c_j| h^j.  O(1), looser than `bounds`;
    min(0, q1 d) + min(0, q2 d^2) for the quadratic part: looser by at most q2 d^2 where the
    parabola turns inside, little on the short intervals this serves."""
    return q0 + min(q1 * d, 0.0) + min(q2 * (d * d), 0.0) - cubic - trunc


@_jit
def lower_bounds_and_tails(C, h: float, trunc):
    """Lower bounds on [0, h] of every row of C (rows are coefficient vectors, trunc their tail
    bounds) and each row's cubic tail sum_{j>=3} |c_j| h^j (see `scaled_lower_bound`)."""
    rows = C.shape[0]
    lb, cubic = np.empty(rows), np.empty(rows)
    for i in range(rows):
        cu, hj = 0.0, h * h
        for j in range(3, C.shape[1]):
            hj *= h
            cu += abs(C[i, j]) * hj
        cubic[i] = cu
        lb[i] = C[i, 0] + _quad_min(C[i, 1], C[i, 2], h) - cu - trunc[i]
    return lb, cubic


@_jit
def _refine(c, n: int, a: float, b: float, pa: float, pb: float) -> float:
    """The root in [a, b] of p, decreasing there with pa = p(a) > 0 >= pb = p(b), to XTOL: the right
    end of a bracket narrowed by safeguarded Newton steps (a bisection whenever a step leaves it),
    so the returned point has p <= 0."""
    lo, hi = a, b
    x = a + (b - a) * pa / (pa - pb) if pa > pb else 0.5 * (a + b)  # the secant first
    for _ in range(200):
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        p, dp = _horner2(c, n, x)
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


@_jit
def _quadratic(c, n: int, lo: float, hi: float):
    """The first root of an exact c0 + c1 s + c2 s^2 (no tail) in (lo, hi]: (root or nan for none,
    True), or (nan, False) when the values cannot decide.

    Whether there is a crossing follows from values, not from computed roots: a line or a
    parabola opening downwards that is positive at both ends is positive between them; one
    opening upwards is lowest at its vertex, which is checked when it lies inside (a dip).  With
    p(hi) <= 0 the first crossing is the smaller root when p opens upwards (p(lo) > 0 puts lo left
    of both roots) and the larger one when it opens downwards (lo lies between them).  That root
    is bracketed by +-_BRACKET (relative) and the bracket checked, p > 0 at its left end and
    p <= 0 at its right end, which by the same argument leaves no earlier crossing whatever the
    root's rounding; then it is refined as any other (so results agree to XTOL).  The same holds
    for a dip below 0 between two positive ends (the vertex lies inside and below 0)."""
    c0 = c[0]
    c1 = c[1] if n > 1 else 0.0
    c2 = c[2] if n > 2 else 0.0
    if not horner(c, n, lo) > 0.0:
        return math.nan, False
    if horner(c, n, hi) > 0.0:
        if c2 <= 0.0:
            return math.nan, True
        v = -c1 / (2.0 * c2)
        if not lo < v < hi:
            return math.nan, True  # monotone on [lo, hi]
        pv, scale = horner(c, n, v), abs(c0) + abs(c1 * v) + abs(c2 * v * v)
        if pv > _MARGIN * scale:
            return math.nan, True  # the dip stays clear of 0
        if pv >= -_MARGIN * scale:
            return math.nan, False  # a dip to about 0
        # a dip below 0 between the ends: its first root, as below
    if c2 == 0.0:
        if not c1 < 0.0:
            return math.nan, False
        r = -c0 / c1
    else:
        disc = c1 * c1 - 4.0 * c2 * c0
        if not disc > 0.0:
            return math.nan, False
        q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
        if q == 0.0:
            return math.nan, False
        r1, r2 = min(q / c2, c0 / q), max(q / c2, c0 / q)
        r = r1 if c2 > 0.0 else r2
    delta = _BRACKET * max(1.0, abs(r))
    a, b = max(lo, r - delta), min(hi, r + delta)
    if not a < b:
        return math.nan, False
    pa, pb = horner(c, n, a), horner(c, n, b)
    if not (pa > 0.0 and pb <= 0.0):
        return math.nan, False
    return _refine(c, n, a, b, pa, pb), True


@_jit
def root(c, lo: float, hi: float, trunc: float, dtrunc: float) -> float:
    """First s in (lo, hi] with p(s) <= 0, where p(lo) > 0; nan if there is none."""
    n = degree_len(c)
    if n <= 3 and trunc == 0.0 and dtrunc == 0.0:  # an exact line or parabola (a kinematic row)
        r, sure = _quadratic(c, n, lo, hi)
        if sure:
            return r
    q = np.empty(n)
    sa, sb = np.empty(_DEPTH), np.empty(_DEPTH)
    ss = np.empty(_DEPTH, dtype=np.bool_)  # p(b) <= 0 is known
    sa[0], sb[0], ss[0] = lo, hi, False
    top = 1
    while top:
        top -= 1
        a, b, sure = sa[top], sb[top], ss[top]
        d = b - a
        shift(c, n, a, q)
        lb, dlo, dhi = bounds(q, n, d, trunc, dtrunc)
        if lb > 0.0 or dlo > 0.0:
            if sure:  # rounding: the bound misses a root at b itself (p(b) == 0), which the evaluation saw
                return b
            continue  # positive throughout, or increasing from a positive value
        if dhi < 0.0:  # decreasing: one root iff p(b) <= 0
            pb = horner(c, n, b)
            if pb <= 0.0:
                return _refine(c, n, a, b, q[0], pb)
            continue
        if d <= T_MIN:
            if horner(c, n, b) <= 0.0:
                return b
            continue  # a tangency: no crossing deeper than the bound's slack
        if top + 2 > _DEPTH:
            raise OverflowError("interval stack exhausted")  # cannot happen: depth <= levels + 1
        m = 0.5 * (a + b)
        if horner(c, n, m) <= 0.0:
            sa[top], sb[top], ss[top] = a, m, True  # a root lies in (a, m]
            top += 1
        else:
            sa[top], sb[top], ss[top] = m, b, sure
            sa[top + 1], sb[top + 1], ss[top + 1] = a, m, False
            top += 2
    return math.nan


@_jit
def _by_key(idx, key, descending: bool) -> None:
    """Sort the indices idx in place by key[idx], stably (insertion sort: a handful of rows)."""
    for i in range(1, idx.shape[0]):
        x = idx[i]
        j = i - 1
        while j >= 0 and ((key[idx[j]] < key[x]) if descending else (key[idx[j]] > key[x])):
            idx[j + 1] = idx[j]
            j -= 1
        idx[j + 1] = x


@_jit
def all_rows(C, lo: float, hi: float, trunc, dtrunc, slack, first_by) -> float:
    """First s in [lo, hi] where every row holds (a conjunction becomes true); nan if never.

    A row holds where p_i <= slack_i and is waited for until p_i <= 0.  Before the latest
    first root of the rows that do not hold yet, that row is still positive, so nothing
    earlier can satisfy the conjunction; from there, check and repeat.  Rows are searched in
    the order of decreasing `first_by` (a good order gives the result sooner; the order matters
    only for a row that touches (0, slack] without reaching 0: docs/simulator.md, Tolerances)."""
    rows = C.shape[0]
    s = lo
    unsat = np.empty(rows, dtype=np.int64)
    while True:
        m = 0
        for i in range(rows):
            if horner(C[i], C.shape[1], s) > slack[i]:
                unsat[m] = i
                m += 1
        if m == 0:
            return s
        _by_key(unsat[:m], first_by, True)
        # nothing before `latest` satisfies the conjunction, so each further row is searched from
        # there (and not at all if it holds there)
        latest = s
        for k in range(m):
            i = unsat[k]
            if latest > s and horner(C[i], degree_len(C[i]), latest) <= slack[i]:
                continue
            r = root(C[i], latest, hi, trunc[i], dtrunc[i])
            if math.isnan(r):
                return math.nan
            latest = r
        s = latest


@_jit
def _any_row(C, lb, hi: float, trunc, dtrunc) -> float:
    """First s in [0, hi] where one row is <= 0 (rows with lb > 0 cannot be); nan if never."""
    cand = np.flatnonzero(lb <= 0.0)
    for i in cand:
        if C[i, 0] <= 0.0:
            return 0.0
    if cand.shape[0] > 1:
        # the likeliest to cross first (a linear extrapolation) first, which shortens the others' search
        key = np.empty(C.shape[0])
        for i in cand:
            key[i] = C[i, 0] / -C[i, 1] if C[i, 1] < 0.0 else hi + C[i, 0]
        _by_key(cand, key, False)
    best = math.nan
    for i in cand:
        r = root(C[i], 0.0, hi if math.isnan(best) else best, trunc[i], dtrunc[i])
        if not math.isnan(r) and (math.isnan(best) or r < best):
            best = r
    return best


@_jit
def _watch(is_all: bool, C, lb, hi: float, trunc, dtrunc, slack) -> float:
    if is_all:
        for i in range(lb.shape[0]):
            if lb[i] > slack[i]:
                return math.nan
        # rows nearest to staying above their slack first: the likeliest to have no root (then the
        # conjunction has none) or the latest one (which is where it can first hold)
        return all_rows(C, 0.0, hi, trunc, dtrunc, slack, lb)
    return _any_row(C, lb, hi, trunc, dtrunc)


@_jit
def _ruled_out(is_all: bool, lb, thr) -> bool:
    """An "all" watch is ruled out when one row stays above its threshold, an "any" watch when
    every row does."""
    for i in range(lb.shape[0]):
        above = lb[i] > thr[i]
        if above == is_all:
            return is_all
    return not is_all


@_jit
def scan(spans, is_all, thr, slack, C, lb, h: float, trunc, dtrunc, cubic):
    """The first firing time in [0, h] among the watches and the watches that fire then
    (inf and none if none fires).

    spans[k] = (first, end) of watch k's rows in C, is_all[k] its kind; per row its threshold
    (an "all" row's slack, else 0), slack, lower bound on [0, h] (lb), tail bounds and cubic tail
    on [0, h] (`lower_bounds_and_tails`).  Watches are searched likeliest first; each later one is
    bounded again on the interval up to the best firing so far (O(1) per row from `cubic`)."""
    nw = spans.shape[0]
    cand = np.empty(nw, dtype=np.int64)
    m = 0
    for k in range(nw):
        i0, i1 = spans[k, 0], spans[k, 1]
        if not _ruled_out(is_all[k], lb[i0:i1], thr[i0:i1]):
            cand[m] = k
            m += 1
    cand = cand[:m]
    if m > 1:  # a guess per row of when it reaches its threshold (only for the order of the search):
        # its linear extrapolation; an "all" watch waits for its latest row, an "any" watch its earliest
        est = np.empty(nw)
        for k in cand:
            e = -math.inf if is_all[k] else math.inf
            for i in range(spans[k, 0], spans[k, 1]):
                q0, q1 = C[i, 0] - thr[i], C[i, 1]
                x = 0.0 if q0 <= 0.0 else (q0 / -q1 if q1 < 0.0 else h + q0)
                e = max(e, x) if is_all[k] else min(e, x)
            est[k] = e
        _by_key(cand, est, False)
    best = math.inf
    fired = np.empty(m)
    lb_hi = np.empty(lb.shape[0])
    lb_at = h
    for j in range(m):
        k = cand[j]
        i0, i1 = spans[k, 0], spans[k, 1]
        hi = min(h, best + SIMULTANEOUS)
        lbk = lb[i0:i1]
        if hi < 0.9 * h:  # an earlier watch fires before h: bound this one again on [0, hi]
            if lb_at != hi:
                f = (hi / h) ** 3
                for i in range(lb.shape[0]):
                    lb_hi[i] = scaled_lower_bound(C[i, 0], C[i, 1], C[i, 2], hi, cubic[i] * f, trunc[i])
                lb_at = hi
            lbk = lb_hi[i0:i1]
            if _ruled_out(is_all[k], lbk, thr[i0:i1]):
                fired[j] = math.nan
                continue
        s = _watch(is_all[k], C[i0:i1], lbk, hi, trunc[i0:i1], dtrunc[i0:i1], slack[i0:i1])
        fired[j] = s
        if not math.isnan(s):
            best = min(best, s)
    hits = np.empty(m, dtype=np.int64)
    n_hits = 0
    for j in range(m):
        if fired[j] <= best + SIMULTANEOUS:  # nan compares false
            hits[n_hits] = cand[j]
            n_hits += 1
    return best, hits[:n_hits]


@_jit
def _tail_factors(h: float, tail_norm: float, norm: float, K: int):
    """Tail factors on [0, h]: |remainder| <= factor * ||w D||_1 ||D^-1 z||_inf, for the value and
    its derivative (tail_norm = ||B^(K+1)|| / (K+1)!, norm = ||B||, B = D^-1 M D):

    sum_{j>K} ||B^j|| h^j / j! <= ||B^(K+1)|| h^(K+1) / (K+1)! / (1 - ||B|| h / (K+2)),

    and the derivative's tail is at most (K+1)/h (1 + ||B|| h) times that; ||B|| h <= (K+2)/2."""
    if tail_norm == 0.0:
        return 0.0, 0.0
    f = tail_norm * h ** (K + 1) / (1.0 - norm * h / (K + 2))
    return f, f * (K + 1) / h * (1.0 + norm * h)


@_jit
def _horner_rows(V, s: float, out) -> None:
    """out = sum_j V[j] s^j (a state on the scan interval's polynomial)."""
    K = V.shape[0] - 1
    out[:] = V[K]
    for j in range(K - 1, -1, -1):
        for n in range(out.shape[0]):
            out[n] = out[n] * s + V[j, n]


@_jit
def flow_scan(t0, z0, t_stop, h_full, phi, P, WP, wn, sth, dinv, tail_norm, norm, spans, is_all, thr, slack,
             grid):
    """engine.AffineFlow.advance, compiled: (t, z, hits, first grid index, number of samples, samples).

    Per scan step [t, t + h]: the rows' Taylor coefficients C (rows x K+1, p_i(s) = sum_j C_ij s^j),
    their tail bounds, lower bounds and cubic tails, and events.scan; grid samples in [t, t + end)
    from the state's polynomial V (K+1 x N, z(t + s) = sum_j V_j s^j); then e^{M h} z for a whole
    step, the polynomial for a shorter one."""
    N = z0.shape[0]
    K = P.shape[0] - 1  # the polynomials' degree
    rows = wn.shape[0]
    i_first = np.searchsorted(grid, t0)
    cap = max(0, np.searchsorted(grid, t_stop, side="right") - i_first + 2)
    Zs = np.empty((cap, N))
    ns = 0
    z = z0.copy()
    t = t0
    C = np.empty((rows, K + 1))
    c_flat = C.reshape(rows * (K + 1))
    trunc, dtrunc = np.empty(rows), np.empty(rows)
    V = np.empty((K + 1, N))
    v_flat, P_flat = V.reshape((K + 1) * N), P.reshape(((K + 1) * N, N))
    g_end = grid[-1] if grid.shape[0] else -math.inf
    f_full, df_full = _tail_factors(h_full, tail_norm, norm, K) if math.isfinite(h_full) else (0.0, 0.0)
    no_hits = np.empty(0, dtype=np.int64)
    while t < t_stop:
        h = min(h_full, t_stop - t)
        best, hits = math.inf, no_hits
        if rows:
            _matvec(WP, z, c_flat)
            f, df = (f_full, df_full) if h == h_full else _tail_factors(h, tail_norm, norm, K)
            zn = 0.0  # ||D^-1 z||_inf
            for n in range(N):
                zn = max(zn, abs(z[n] * dinv[n]))
            for i in range(rows):
                C[i, 0] -= sth[i]
                trunc[i], dtrunc[i] = wn[i] * (zn * f), wn[i] * (zn * df)
            lb, cubic = lower_bounds_and_tails(C, h, trunc)
            best, hits = scan(spans, is_all, thr, slack, C, lb, h, trunc, dtrunc, cubic)
        hit = hits.shape[0] > 0
        samples = g_end >= t
        if hit or samples or h != h_full:  # the state's polynomial on this interval is needed
            _matvec(P_flat, z, v_flat)
        if samples:
            i0, i1 = np.searchsorted(grid, t), np.searchsorted(grid, t + (best if hit else h))
            for i in range(i0, i1):
                _horner_rows(V, grid[i] - t, Zs[ns])
                ns += 1
        z_next = np.empty(N)
        if hit:
            _horner_rows(V, best, z_next)
            return t + best, z_next, hits, i_first, ns, Zs
        if h == h_full:
            _matvec(phi, z, z_next)
        else:
            _horner_rows(V, h, z_next)
        z = z_next
        t = t + h if h < t_stop - t else t_stop
    return t_stop, z, no_hits, i_first, ns, Zs


@_jit
def _matvec(A, x, out) -> None:
    """out = A x (a few rows of a few columns: loops beat a BLAS call here)."""
    for r in range(A.shape[0]):
        acc = 0.0
        for n in range(x.shape[0]):
            acc += A[r, n] * x[n]
        out[r] = acc


# --- Python entry points ---------------------------------------------------------------------

def first_root(c: np.ndarray, lo: float, hi: float, trunc: float, dtrunc: float) -> float | None:
    """First s in (lo, hi] with p(s) <= 0, where p(lo) > 0; None if there is none."""
    r = root(np.ascontiguousarray(c, dtype=float), float(lo), float(hi), float(trunc), float(dtrunc))
    return None if math.isnan(r) else r


def first_all(C: np.ndarray, lo: float, hi: float, trunc: np.ndarray, dtrunc: np.ndarray,
              slack: np.ndarray | None = None) -> float | None:
    """First s in [lo, hi] where every row holds (p_i <= slack_i, default 0); None if never."""
    C = np.ascontiguousarray(C, dtype=float)
    slack = np.zeros(C.shape[0]) if slack is None else np.asarray(slack, dtype=float)
    r = all_rows(C, float(lo), float(hi), np.asarray(trunc, dtype=float), np.asarray(dtrunc, dtype=float),
                 slack, np.zeros(C.shape[0]))
    return None if math.isnan(r) else r


_UNSURE = object()  # the closed form cannot decide: search as for any polynomial


def first_root_quadratic(cl: list[float], lo: float, hi: float):
    """The closed form's answer for an exact row of degree <= 2: a root, None, or _UNSURE."""
    c = np.zeros(3)
    c[:len(cl)] = cl
    r, sure = _quadratic(c, degree_len(c), float(lo), float(hi))
    return _UNSURE if not sure else None if math.isnan(r) else r
