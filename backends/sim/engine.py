"""Flowing inside one location until the first watched event: exact for affine flows.

`AffineFlow` integrates z' = M z exactly.  The matrix exponential of the augmented matrix
M (inputs and the constant 1 are part of z, so one M serves every input value) is computed
once per location with scipy.linalg.expm, for the scan step h; inside a scan interval the
state and every constraint are the Taylor polynomials of events.py (exact to rounding),
which give dense output and the guaranteed first crossings.  h is the largest step whose
Taylor tail is below 1e-17 (relative) and whose largest term is at most 8 |z| (so that the
sum loses no accuracy), measured in balanced coordinates: 17 s for the S-MOHA location,
1.4 s for PD's.

`IvpFlow` is the fallback for nonlinear locations: scipy's solve_ivp (DOP853, rtol 1e-10,
atol 1e-12) with one terminal event function per watched constraint.  It finds every
crossing the integrator's steps reveal, but cannot promise to see a dip between steps.

A Watch is a set of constraint rows g_i with a sign and a threshold: p_i = sigma (g_i - theta_i).
An "all" watch fires when every p_i <= 0 (a guard becomes true), an "any" watch when one
p_i <= 0 (an invariant is left, a guard stops holding).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hybridc.backends.sim.events import (
    _JF,
    K,
    first_all,
    first_root,
    lower_bounds,
    lower_bounds_and_tails,
    lower_bounds_many_and_tails,
    scaled_lower_bounds,
)
from hybridc.backends.sim.model import Row

SIMULTANEOUS = 1e-9  # s: watches firing this close together fire together


@dataclass
class Watch:
    kind: str                   # "all" or "any"
    rows: list[Row]
    sigma: float
    theta: np.ndarray
    tag: tuple                  # what the run loop does when it fires
    W: np.ndarray | None = None  # stacked w of the rows, when all are affine
    slack: np.ndarray | None = None  # "all": a row with p <= slack counts as holding (p <= 0 is its crossing)

    def __post_init__(self) -> None:
        if self.W is None and all(r.w is not None for r in self.rows):
            self.W = np.array([r.w for r in self.rows]).reshape(len(self.rows), -1)
        if self.slack is None:
            self.slack = np.zeros(len(self.rows))

    def p(self, z: np.ndarray) -> np.ndarray:
        return self.sigma * (np.array([r.value(z) for r in self.rows]) - self.theta)

    def holds(self, z: np.ndarray) -> bool:
        p = self.p(z)
        return bool(np.all(p <= self.slack)) if self.kind == "all" else bool(np.any(p <= 0.0))


@dataclass
class Advance:
    t: float
    z: np.ndarray
    hits: list[int]             # indices of the watches that fired at t (empty: reached t_stop)
    sample_t: list[np.ndarray] = field(default_factory=list)
    sample_z: list[np.ndarray] = field(default_factory=list)
    pieces: list[tuple] = field(default_factory=list)  # solve_ivp only: (t0, t1, OdeSolution, z0)


class AffineFlow:
    """Exact flow of one affine location."""

    integrator = "exact (matrix exponential)"

    def __init__(self, M: np.ndarray):
        from scipy.linalg import expm, matrix_balance  # here: scipy costs 0.4 s of every hybridc command

        self.M = M
        # Norms are taken in balanced coordinates B = D^-1 M D (scipy's matrix_balance), where the
        # kinematic chains x' = v, v' = a no longer inflate them; the polynomial itself is in z.
        Bal, (d, _) = matrix_balance(M, permute=False, separate=True)
        self.d = d
        self.norm = _norm(Bal)
        P, Pb = [np.eye(M.shape[0])], [np.eye(M.shape[0])]
        for j in range(1, K + 2):
            P.append(P[-1] @ M / j)
            Pb.append(Pb[-1] @ Bal / j)
        self.tail_norm = _norm(Pb[K + 1])                # ||B^(K+1)|| / (K+1)!
        self.h = _step([_norm(p) for p in Pb[:K + 1]], self.tail_norm, self.norm)
        self.P = np.array(P[:K + 1])                     # M^j / j!, j = 0..K
        self.phi = expm(M * self.h) if math.isfinite(self.h) else np.eye(M.shape[0])
        # components with a zero row in M (inputs, the constant 1) are exactly constant along the flow
        self.still = np.flatnonzero(~M.any(axis=1))
        self.phi[self.still] = np.eye(M.shape[0])[self.still]
        self._stacks: dict[int, tuple] = {}
        # per-step constants of the whole scan step
        self.dinv = (1.0 / d).tolist()
        self._trunc_full = self._trunc(self.h) if math.isfinite(self.h) else (0.0, 0.0)
        self._hp_full = self.h ** _JF[3:] if math.isfinite(self.h) else None

    def _trunc(self, h: float) -> tuple[float, float]:
        """Tail factors: |remainder| <= factor * ||w D||_1 ||D^-1 z||_inf, for the value and its derivative.

        sum_{j>K} ||B^j|| h^j / j! <= ||B^(K+1)|| h^(K+1) / (K+1)! / (1 - ||B|| h / (K+2)),
        and the derivative's tail is at most (K+1)/h (1 + ||B|| h) times that; ||B|| h <= (K+2)/2.
        """
        if self.tail_norm == 0.0:
            return 0.0, 0.0
        f = self.tail_norm * h ** (K + 1) / (1.0 - self.norm * h / (K + 2))
        return f, f * (K + 1) / h * (1.0 + self.norm * h)

    def state_at(self, z0: np.ndarray, s: float) -> np.ndarray:
        """z(s) from z(0) by a fresh matrix exponential (a reference for tests)."""
        from scipy.linalg import expm

        return expm(self.M * s) @ z0

    def dense(self, z0: np.ndarray, s: float) -> np.ndarray:
        """Dense output z(s): whole scan steps by e^{M h}, the rest by the Taylor polynomial."""
        k = int(s // self.h) if math.isfinite(self.h) else 0
        z = z0
        for _ in range(k):
            z = self.phi @ z
        return _poly(self.P @ z, s - k * self.h)

    def _rows(self, st: Stack) -> tuple[np.ndarray, np.ndarray]:
        """(sigma_i w_i M^j / j! stacked: rows (K+1) x N, ||w_i D||_1) for a stack, computed once."""
        key = id(st)
        got = self._stacks.get(key)
        if got is None or got[0] is not st:
            WP = np.einsum("rn,jnm->rjm", st.sig[:, None] * st.W, self.P).reshape(-1, self.M.shape[0])
            got = (st, np.ascontiguousarray(WP), np.abs(st.W * self.d).sum(axis=1))
            self._stacks[key] = got  # keeps `st` alive, so its id stays unique
        return got[1], got[2]

    def advance(self, t0: float, z0: np.ndarray, t_stop: float, watches: list[Watch],
                grid: np.ndarray, stacked: Stack | None = None, theta: np.ndarray | None = None) -> Advance:
        """Flow from (t0, z0) to the first watched event or t_stop.  `theta`: the watches' thresholds
        (default: read from the watches now)."""
        st = stacked or Stack(watches)
        W, sig = st.W, st.sig
        if W is not None:
            WP, wn = self._rows(st)
            sth = sig * (st.theta(watches) if theta is None else theta)
        out = Advance(t_stop, z0, [])
        t, z = t0, z0
        dinv = self.dinv
        while t < t_stop:
            h = min(self.h, t_stop - t)
            best, hits = math.inf, []
            if W is not None:
                C = (WP @ z).reshape(-1, K + 1)              # (rows, K+1): p_i(s) = sum_j C_ij s^j
                C[:, 0] -= sth
                f, df = self._trunc_full if h == self.h else self._trunc(h)
                zn = max(abs(x * y) for x, y in zip(z.tolist(), dinv, strict=True))  # ||D^-1 z||_inf
                trunc, dtrunc = wn * (zn * f), wn * (zn * df)
                lb, cubic = lower_bounds_and_tails(C, h, trunc, self._hp_full if h == self.h else None)
                cand = _candidates(st, (lb > st.thr).tolist())
                if cand:
                    best, hits = _scan(st, watches, cand, C, lb, h, trunc, dtrunc, cubic)
            end = best if hits else h
            V = None
            if hits or len(grid) and grid[-1] >= t:
                V = self.P @ z                               # (K+1, N): z(t + s) = sum V_j s^j
                _samples(out, grid, t, t + end, V)
            if hits:
                out.t, out.z, out.hits = t + best, _poly(V, best), hits
                return out
            if h == self.h:
                z = self.phi @ z
            else:
                z = _poly(self.P @ z if V is None else V, h)
            t = t + h if h < t_stop - t else t_stop
        out.t, out.z = t_stop, z
        return out

    def advance_many(self, starts: list[tuple[float, np.ndarray, float, np.ndarray]], watches: list[Watch],
                     grid: np.ndarray, stacked: Stack) -> list[Advance]:
        """`advance` for several runs with the same watches at once: starts are (t0, z0, t_stop, theta).

        Per scan step, the Taylor coefficients of every row of every run, their tails and their
        lower bounds are one array operation for all runs, and so is e^{M h} z for the runs that
        take a whole step; only a run whose bounds admit an event is searched on its own (the same
        search as `advance`).  Results equal `advance`'s run by run, up to rounding.
        """
        st = stacked
        if st.W is None:
            return [self.advance(t0, z0, ts, watches, grid, st, th) for t0, z0, ts, th in starts]
        WP, wn = self._rows(st)
        outs = [Advance(ts, z0, []) for _, z0, ts, _ in starts]
        T = np.array([s[0] for s in starts], dtype=float)
        TS = np.array([s[2] for s in starts], dtype=float)
        Z = np.array([s[1] for s in starts], dtype=float)
        STH = st.sig * np.array([s[3] for s in starts], dtype=float)
        rows = st.W.shape[0]
        active = np.flatnonzero(T < TS)
        for r in np.flatnonzero(T >= TS).tolist():
            outs[r].t, outs[r].z = float(TS[r]), Z[r].copy()
        g_end = grid[-1] if len(grid) else -math.inf
        while active.size:
            t, ts, z = T[active], TS[active], Z[active]
            h = np.minimum(self.h, ts - t)
            C = (z @ WP.T).reshape(len(active), rows, K + 1)
            C[:, :, 0] -= STH[active]
            f, df = self._trunc_many(h)
            zn = np.max(np.abs(z / self.d), axis=1)
            trunc, dtrunc = (zn * f)[:, None] * wn, (zn * df)[:, None] * wn
            lb, cubic = lower_bounds_many_and_tails(C, h, trunc)
            excl = lb > st.thr
            if len(st.spans) > 1:
                some = np.logical_or.reduceat(excl, st.starts, axis=1)
                every = np.logical_and.reduceat(excl, st.starts, axis=1)
                poss = np.where(st.is_all, ~some, ~every)
            else:
                poss = ~(excl.any(axis=1) if st.is_all[0] else excl.all(axis=1))[:, None]
            busy = poss.any(axis=1).tolist()
            whole = h == self.h
            znew = z @ self.phi.T
            done = np.zeros(len(active), dtype=bool)
            hl, tl, tsl = h.tolist(), t.tolist(), ts.tolist()
            for i, r in enumerate(active.tolist()):
                best, hits = math.inf, []
                if busy[i]:
                    best, hits = _scan(st, watches, np.flatnonzero(poss[i]).tolist(), C[i], lb[i], hl[i],
                                       trunc[i], dtrunc[i], cubic[i])
                end = best if hits else hl[i]
                V = None
                if hits or g_end >= tl[i]:
                    V = self.P @ z[i]
                    _samples(outs[r], grid, tl[i], tl[i] + end, V)
                if hits:
                    outs[r].t, outs[r].z, outs[r].hits = tl[i] + best, _poly(V, best), hits
                    done[i] = True
                    continue
                if not whole[i]:
                    znew[i] = _poly(self.P @ z[i] if V is None else V, hl[i])
                T[r] = tl[i] + hl[i] if hl[i] < tsl[i] - tl[i] else tsl[i]
                if T[r] >= tsl[i]:
                    outs[r].t, outs[r].z = float(T[r]), znew[i].copy()
                    done[i] = True
            Z[active] = znew
            active = active[~done]
        return outs

    def _trunc_many(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`_trunc` for an array of steps."""
        if self.tail_norm == 0.0:
            return np.zeros_like(h), np.zeros_like(h)
        f = self.tail_norm * h ** (K + 1) / (1.0 - self.norm * h / (K + 2))
        return f, f * (K + 1) / h * (1.0 + self.norm * h)


def _candidates(st: Stack, excl: list[bool]) -> list[int]:
    """Watches not ruled out on the interval: an "all" watch is ruled out if one of its rows stays
    above its slack, an "any" watch if every row stays positive (`excl`: the rows that do).
    Plain lists: a few watches of a few rows each, where numpy's per-call cost dominates."""
    out = []
    for k, (i0, i1) in enumerate(st.spans):
        ex = excl[i0:i1]
        if not (any(ex) if st.is_all_l[k] else all(ex)):
            out.append(k)
    return out


def _scan(st: Stack, watches: list[Watch], cand: list[int], C: np.ndarray, lb: np.ndarray, h: float,
          trunc: np.ndarray, dtrunc: np.ndarray, cubic: np.ndarray | None = None) -> tuple[float, list[int]]:
    """The first firing time in [0, h] among the candidate watches and the watches that fire then.

    A watch has a few rows, so its bounds and decisions are plain Python floats (a numpy call on a
    handful of numbers costs more than the arithmetic).  `cubic`: the rows' cubic tails on [0, h]
    (events.lower_bounds_and_tails), for an O(1) bound on a shorter interval before the full one."""
    best, found = math.inf, []
    if len(cand) > 1:  # the likeliest first firing first: the others are then bounded on a shorter interval
        est = _estimates(C, st.thr, h)
        cand = sorted(cand, key=lambda k: max(est[slice(*st.spans[k])]) if st.is_all_l[k]
                      else min(est[slice(*st.spans[k])]))
    lb_at, lb_hi = h, None  # the rows' lower bounds on [0, lb_at], computed when first needed
    trl, dtrl = trunc.tolist(), dtrunc.tolist()
    lbl = None
    for k in cand:
        i0, i1 = st.spans[k]
        hi = min(h, best + SIMULTANEOUS)
        Ck = C[i0:i1]
        trk = trl[i0:i1]
        if hi < 0.9 * h:  # an earlier watch fires before h: bound this one again on [0, hi]
            if lb_at != hi:  # O(1) per row, from the tails on [0, h]
                lb_hi = (scaled_lower_bounds(C, hi, h, cubic, trunc) if cubic is not None
                         else lower_bounds(C, hi, trunc)).tolist()
                lb_at = hi
            lbk = lb_hi[i0:i1]
            if _excluded(st.is_all_l[k], lbk, st.thr_l[i0:i1]):
                continue
        else:
            if lbl is None:
                lbl = lb.tolist()
            lbk = lbl[i0:i1]
        s = _first(watches[k].kind, Ck, lbk, hi, trk, dtrl[i0:i1], st.slack_l[i0:i1])
        if s is not None:
            found.append((s, k))
            best = min(best, s)
    return best, [k for s, k in found if s <= best + SIMULTANEOUS]


def _estimates(C: np.ndarray, thr: np.ndarray, h: float) -> list[float]:
    """A guess per row (only for the order of the search, never for a decision) of when it reaches
    its threshold: its linear extrapolation (0 if it is there, h + the distance if it moves away).
    An "all" watch waits for its latest row, an "any" watch for its earliest."""
    q0, q1 = C[:, 0] - thr, C[:, 1]
    down = q1 < 0.0
    est = np.where(down, q0 / np.where(down, -q1, 1.0), h + q0)
    return np.where(q0 <= 0.0, 0.0, est).tolist()


def _excluded(is_all: bool, lb: list[float], thr: list[float]) -> bool:
    """A watch is ruled out: an "all" watch when one row stays above its threshold, an "any" watch
    when every row does."""
    above = (x > y for x, y in zip(lb, thr, strict=True))
    return any(above) if is_all else all(above)


def _norm(A: np.ndarray) -> float:
    return float(np.max(np.sum(np.abs(A), axis=1))) if A.size else 0.0


GROWTH = 8.0  # the largest term of the Taylor polynomial may be this many times |z| (conditioning)


def _step(norms: list[float], tail_norm: float, norm: float) -> float:
    """The scan step: terms ||B^j|| h^j / j! <= GROWTH, tail <= 1e-17 (relative), ||B|| h <= (K+2)/2."""
    if norm == 0.0:
        return math.inf

    def ok(h: float) -> bool:
        return (max(nj * h ** j for j, nj in enumerate(norms)) <= GROWTH and tail_norm * h ** (K + 1) <= 1e-17
                and norm * h <= (K + 2) / 2)

    h = 1.0 / norm
    while not ok(h):
        h /= 2
    while ok(2 * h) and h < 1e6:
        h *= 2
    lo, hi = h, 2 * h  # bisect between a step that is fine and one that is not
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _first(kind: str, C: np.ndarray, lb: list[float], hi: float, trunc: list[float], dtrunc: list[float],
           slack: list[float]) -> float | None:
    rows = range(len(lb))
    if kind == "all":
        if any(x > y for x, y in zip(lb, slack, strict=True)):
            return None
        # rows nearest to staying above their slack first: the likeliest to have no root (then the
        # conjunction has none) or the latest one (which is where it can first hold)
        return first_all(C, 0.0, hi, trunc, dtrunc, slack, first_by=lb)
    cand = [i for i in rows if lb[i] <= 0.0]
    if len(cand) > 1:
        # the likeliest to cross first (a linear extrapolation) first, which shortens the others' search
        q = C[:, :2].tolist()
        if any(q[i][0] <= 0.0 for i in cand):
            return 0.0
        cand.sort(key=lambda i: q[i][0] / -q[i][1] if q[i][1] < 0.0 else hi + q[i][0])
    elif cand and C[cand[0], 0] <= 0.0:
        return 0.0
    best = None
    for i in cand:
        r = first_root(C[i], 0.0, hi if best is None else best, trunc[i], dtrunc[i])
        if r is not None and (best is None or r < best):
            best = r
    return best


class Stack:
    """The rows of some watches stacked into one matrix (reusable while the watches are)."""

    def __init__(self, watches: list[Watch]):
        self.W = self.sig = self.slack = self.wn = self.keep = None
        self.spans: list[tuple[int, int]] = []
        if not watches:
            return
        if any(w.W is None for w in watches):
            raise ValueError("an affine flow needs affine watches")
        # A row that repeats within a watch (a guard and the target's invariant often share one) is
        # kept once: the same w, tolerance and threshold give the same polynomial and the same root.
        # (The run loop derives every threshold from the row, so repeats stay equal when it resets them.)
        keep, i = [], 0
        for w in watches:
            seen = set()
            start = len(keep)
            for j, r in enumerate(w.rows):
                key = (w.W[j].tobytes(), float(w.theta[j]), float(w.slack[j]), r.tol, r.strict)
                if key not in seen:
                    seen.add(key)
                    keep.append(i + j)
            self.spans.append((start, len(keep)))
            i += len(w.rows)
        self.keep = np.array(keep) if len(keep) < i else None  # None: nothing repeats
        sel = slice(None) if self.keep is None else self.keep
        self.W = np.vstack([w.W for w in watches])[sel]
        self.sig = np.concatenate([np.full(len(w.rows), w.sigma) for w in watches])[sel]
        self.slack = np.concatenate([w.slack for w in watches])[sel]
        self.wn = np.sum(np.abs(self.W), axis=1)
        self.is_all = np.array([w.kind == "all" for w in watches])
        self.thr = np.concatenate([w.slack if w.kind == "all" else np.zeros(len(w.rows)) for w in watches])[sel]
        self.starts = np.array([a for a, _ in self.spans])
        self.thr_l, self.slack_l = self.thr.tolist(), self.slack.tolist()  # for the per-watch decisions
        self.is_all_l = self.is_all.tolist()

    def theta(self, watches: list[Watch]) -> np.ndarray | None:
        """The thresholds of the stacked rows, read from the watches now."""
        if not watches:
            return None
        th = np.concatenate([w.theta for w in watches])
        return th if self.keep is None else th[self.keep]


_POW = np.arange(K + 1, dtype=float)  # float exponents: faster than integer ones


def _poly(V: np.ndarray, s: float) -> np.ndarray:
    return (s ** _POW) @ V


def _samples(out: Advance, grid: np.ndarray, t0: float, t1: float, V: np.ndarray) -> None:
    """Grid samples in [t0, t1) from the scan interval's polynomial."""
    i0, i1 = np.searchsorted(grid, (t0, t1), side="left").tolist()
    if i1 > i0:
        # powers s^j by repeated multiplication (one accumulate beats a power per entry)
        S = np.empty((i1 - i0, K + 1))
        S[:, 0] = 1.0
        S[:, 1:] = (grid[i0:i1] - t0)[:, None]
        np.multiply.accumulate(S, axis=1, out=S)
        out.sample_t.append(grid[i0:i1])
        out.sample_z.append(S @ V)


class IvpFlow:
    """solve_ivp with events, for locations that are not affine (or to cross-check the exact flow)."""

    integrator = "solve_ivp (DOP853)"

    def __init__(self, flow_fn, n: int, rtol: float = 1e-10, atol: float = 1e-12, max_step: float = 0.5):
        self.flow_fn, self.n = flow_fn, n
        self.rtol, self.atol, self.max_step = rtol, atol, max_step

    def advance(self, t0: float, z0: np.ndarray, t_stop: float, watches: list[Watch],
                grid: np.ndarray) -> Advance:
        from scipy.integrate import solve_ivp

        n = self.n
        tail = z0[n:].copy()
        out = Advance(t_stop, z0, [])

        def full(y):
            return np.concatenate([y, tail])

        def rhs(_t, y):
            return self.flow_fn(full(y))

        t, y = t0, z0[:n].copy()
        while True:
            z = full(y)
            hits = _holding(watches, z)
            if hits:
                out.t, out.z, out.hits = t, z, hits
                return out
            events = []
            for w in watches:
                p = w.p(z)
                for i, row in enumerate(w.rows):
                    if w.kind == "all" and p[i] <= max(1e-3 * row.tol, w.slack[i]):
                        continue  # already holds; the conjunction is checked whenever another row crosses

                    def ev(_t, yy, row=row, s=w.sigma, th=float(w.theta[i])):
                        return s * (row.fn(full(yy)) - th)
                    ev.terminal, ev.direction = True, -1
                    events.append(ev)
            if t >= t_stop:
                out.t, out.z = t_stop, z
                return out
            sol = solve_ivp(rhs, (t, t_stop), y, method="DOP853", rtol=self.rtol, atol=self.atol,
                            events=events or None, dense_output=True, max_step=self.max_step)
            if sol.status == -1:
                raise FloatingPointError(sol.message)
            t_end = float(sol.t[-1])
            i0, i1 = np.searchsorted(grid, [t, t_end], side="left")
            if i1 > i0:
                out.sample_t.append(grid[i0:i1])
                ys = sol.sol(grid[i0:i1]).T
                out.sample_z.append(np.hstack([ys, np.tile(tail, (len(ys), 1))]))
            out.pieces.append((t, t_end, sol.sol, z))
            y = sol.y[:, -1].copy()
            t = t_end
            if sol.status != 1:
                out.t, out.z = t_stop, full(y)
                return out


def _holding(watches: list[Watch], z: np.ndarray) -> list[int]:
    """Watches that hold at z, up to a slack of 1e-3 of each row's tolerance (the event's root error)."""
    hits = []
    for k, w in enumerate(watches):
        slack = np.maximum([1e-3 * r.tol for r in w.rows], w.slack if w.kind == "all" else 0.0)
        p = w.p(z)
        if np.all(p <= slack) if w.kind == "all" else np.any(p <= slack):
            hits.append(k)
    return hits
