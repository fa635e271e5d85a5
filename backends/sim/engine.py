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

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from hybridc.backends.sim.model import Row

K = 20  # the degree of the Taylor polynomials of the flow (events.py takes it from the arrays)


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

        from hybridc.backends.sim.events import flow_scan  # and numba 0.1-0.3 s

        self._flow_scan = flow_scan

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
        self.dinv = 1.0 / d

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
                grid: np.ndarray, stacked: Stack | None = None) -> Advance:
        """Flow from (t0, z0) to the first watched event or t_stop (the watches' thresholds as they
        are now)."""
        st = stacked or Stack(watches)
        if st.W is not None:
            WP, wn = self._rows(st)
            sth = st.sig * st.theta(watches)
            spans, is_all, thr, slack = st.spans_a, st.is_all, st.thr, st.slack
        else:
            WP, wn, sth, spans, is_all, thr, slack = _no_rows(self.M.shape[0])
        t, z, hits, i0, ns, Zs = self._flow_scan(float(t0), z0, float(t_stop), self.h, self.phi, self.P, WP, wn, sth,
                                          self.dinv, self.tail_norm, self.norm, spans, is_all, thr, slack, grid)
        out = Advance(t, z, hits.tolist())
        if ns:
            out.sample_t.append(grid[i0:i0 + ns])
            out.sample_z.append(Zs[:ns])
        return out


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


class Stack:
    """The rows of some watches stacked into one matrix (reusable while the watches are)."""

    def __init__(self, watches: list[Watch]):
        self.W = self.sig = self.slack = self.keep = None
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
        self.is_all = np.array([w.kind == "all" for w in watches])
        self.thr = np.concatenate([w.slack if w.kind == "all" else np.zeros(len(w.rows)) for w in watches])[sel]
        self.spans_a = np.array(self.spans, dtype=np.int64)  # for events.scan

    def theta(self, watches: list[Watch]) -> np.ndarray | None:
        """The thresholds of the stacked rows, read from the watches now."""
        if not watches:
            return None
        th = np.concatenate([w.theta for w in watches])
        return th if self.keep is None else th[self.keep]


_POW = np.arange(K + 1, dtype=float)  # float exponents: faster than integer ones


def _poly(V: np.ndarray, s: float) -> np.ndarray:
    return (s ** _POW) @ V


@functools.cache
def _no_rows(n: int) -> tuple:
    """The (empty) row arrays of a flow with no watches, in a state of n components."""
    return (np.zeros((0, n)), np.zeros(0), np.zeros(0), np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=bool),
            np.zeros(0), np.zeros(0))


def compile_now() -> None:
    """Compile (or load from numba's cache) the flow and its event search: before forking workers
    that would each do it."""
    flow = AffineFlow(np.array([[0.0, 1.0], [0.0, 0.0]]))
    row = Row("x <= 0", lambda z: z[0], np.array([1.0, 0.0]))
    watch = Watch("all", [row], 1.0, np.zeros(1), ("guard", 0), slack=np.full(1, 1e-9))
    flow.advance(0.0, np.array([1.0, -1.0]), 2.0, [watch], np.arange(3) * 0.5)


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
