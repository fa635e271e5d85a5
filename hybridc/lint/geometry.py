"""Polyhedra over the network's variables, and the few small LPs the lint rules ask.

A `Poly` is a conjunction of rows a . x <= b and equalities e . x = f over one fixed
variable order.  Every row is normalised to |a| = 1, so a slack or a margin is a
Euclidean distance (in the mixed units of the variables) and one tolerance serves
every rule.

How strictness is read (docs/lint.md, "Numbers"):
- "Is there a point?" reads every strict inequality as non-strict (the closure), as
  SpaceEx and most verifiers do; a model whose meaning hangs on that difference is
  fragile anyway.
- "Is there a point strictly inside?" asks for slack >= MARGIN on the rows concerned.
- "Is this part of a set covered by those sets?" looks for a witness that is inside
  the part and at least MARGIN outside each of the others, and that keeps MARGIN of
  slack on every row except the ones that pin it to a facet (the relative interior):
  slivers thinner than MARGIN and sets that merely touch do not count.

LPs are solved by scipy's HiGHS, many at a time (independent problems as one
block-diagonal LP: scipy's per-call overhead is far larger than these LPs).  A coverage
query that splits into more than NODE_BUDGET pieces gives up and answers "no witness",
so a rule can miss a problem but never invents one because of the budget.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MARGIN = 1e-6  # "strictly": this much slack, as a distance
TOL = 1e-9     # two normalised rows with coefficients this close are the same row
NODE_BUDGET = 400  # pieces one coverage query may split into before it gives up


@dataclass(frozen=True)
class Tag:
    """Where a row comes from, for messages and for reasoning about Voronoi cells."""

    text: str                          # how it reads, e.g. "x_l - x_f >= t_h * v_f"
    cell: tuple[str, str] | None = None  # (partition, cell) whose polytope the row bounds
    neighbour: str | None = None       # the cell across this row (a Voronoi facet)


@dataclass(frozen=True, eq=False)
class Poly:
    A: np.ndarray               # (m, n), rows of norm 1
    b: np.ndarray               # (m,)
    tags: tuple[Tag, ...]       # one per row of A
    E: np.ndarray               # (k, n), rows of norm 1
    f: np.ndarray               # (k,)
    cells: frozenset = frozenset()  # (partition, cell) pairs known to contain the whole set
    false: bool = False         # a constant contradiction (an empty cell, `false`)
    etags: tuple[Tag, ...] = ()  # one per row of E, where known

    @staticmethod
    def universe(n: int) -> Poly:
        return Poly(np.zeros((0, n)), np.zeros(0), (), np.zeros((0, n)), np.zeros(0))

    @property
    def n(self) -> int:
        return self.A.shape[1]

    def __and__(self, other: Poly) -> Poly:
        return Poly(np.vstack([self.A, other.A]), np.concatenate([self.b, other.b]), self.tags + other.tags,
                    np.vstack([self.E, other.E]), np.concatenate([self.f, other.f]),
                    self.cells | other.cells, self.false or other.false, self.eq_tags() + other.eq_tags())

    def eq_tags(self) -> tuple[Tag, ...]:
        return self.etags if len(self.etags) == len(self.f) else (Tag("an equality"),) * len(self.f)

    def with_rows(self, rows: list[tuple[np.ndarray, float, Tag]]) -> Poly:
        """Add rows a . x <= b (normalised here; a zero row is kept only as a contradiction)."""
        if not rows:
            return self
        A = np.array([a for a, _, _ in rows], dtype=float).reshape(len(rows), self.n)
        b = np.array([bb for _, bb, _ in rows], dtype=float)
        norm = np.linalg.norm(A, axis=1)
        keep = norm > TOL
        false = self.false or bool(np.any(b[~keep] < -TOL))
        tags = self.tags + tuple(t for (_, _, t), k in zip(rows, keep) if k)
        return Poly(np.vstack([self.A, A[keep] / norm[keep, None]]), np.concatenate([self.b, b[keep] / norm[keep]]),
                    tags, self.E, self.f, self.cells, false, self.etags)

    def with_eqs(self, rows: list[tuple], tags: list[Tag] | None = None) -> Poly:
        """Add equalities e . x = f (normalised; a zero row is kept only as a contradiction)."""
        E, f, false, etags = [self.E], [self.f], self.false, list(self.eq_tags())
        for k, (a, ff) in enumerate(rows):
            norm = float(np.linalg.norm(a))
            if norm <= TOL:
                false |= abs(ff) > TOL
                continue
            E.append((a / norm)[None, :])
            f.append(np.array([ff / norm]))
            etags.append(tags[k] if tags else Tag("an equality"))
        return Poly(self.A, self.b, self.tags, np.vstack(E), np.concatenate(f), self.cells, false, tuple(etags))

    def with_cells(self, cells) -> Poly:
        return Poly(self.A, self.b, self.tags, self.E, self.f, self.cells | frozenset(cells), self.false, self.etags)

    def shrink(self, margin: float = MARGIN) -> Poly:
        """Every inequality tightened by `margin`: a point of the result is strictly inside."""
        return Poly(self.A, self.b - margin, self.tags, self.E, self.f, self.cells, self.false, self.etags)

    def grow(self, margin: float) -> Poly:
        return Poly(self.A, self.b + margin, self.tags, self.E, self.f, self.cells, self.false, self.etags)


# ------------------------------------------------------------------ LPs

@dataclass
class Stats:
    """LPs solved (blocks: the small problems inside them), for the benchmark; and a cache."""

    solved: int = 0
    blocks: int = 0
    cache: dict = field(default_factory=dict)


STATS = Stats()
CHUNK = 128          # blocks per batched LP: HiGHS gets slower per block beyond a few hundred
FEAS_TOL = 1e-7      # a block is feasible when its least violation is below this


def _columns(P: Poly, extra: np.ndarray | None = None) -> np.ndarray:
    """Indices of the variables the LP needs (the others stay 0 in a witness)."""
    used = np.any(P.A != 0, axis=0) | np.any(P.E != 0, axis=0)
    if extra is not None:
        used |= extra != 0
    return np.flatnonzero(used)


def _linprog(c, A, b, lb, ub):
    from scipy.optimize import linprog  # here, not at the top: scipy.optimize costs 0.4 s of every CLI start

    STATS.solved += 1
    return linprog(c, A_ub=A if A.shape[0] else None, b_ub=b if len(b) else None,
                   bounds=np.c_[lb, ub], method="highs")


def _blocks(problems: list[tuple]) -> list[np.ndarray | None]:
    """Solve independent LPs min c . x, A x <= b, lb <= x <= ub together.

    Block-diagonal, so the joint optimum is every block's own optimum.  Returns each
    block's x, or None when that block is infeasible or unbounded (or the solver fails).
    Problems go CHUNK at a time; when a joint solve fails, each block is solved alone,
    which tells the failing block apart from the others.
    """
    from scipy import sparse

    out: list = []
    for start in range(0, len(problems), CHUNK):
        chunk = problems[start:start + CHUNK]
        STATS.blocks += len(chunk)
        if len(chunk) > 1:
            res = _linprog(np.concatenate([c for c, *_ in chunk]),
                           sparse.block_diag([A for _, A, *_ in chunk], format="csr"),
                           np.concatenate([b for _, _, b, *_ in chunk]),
                           np.concatenate([lb for *_, lb, _ in chunk]), np.concatenate([ub for *_, ub in chunk]))
            if res.status == 0 and res.x is not None:
                out += np.split(res.x, np.cumsum([len(c) for c, *_ in chunk])[:-1])
                continue
        for c, A, b, lb, ub in chunk:
            res = _linprog(c, A, b, lb, ub)
            out.append(res.x if res.status == 0 and res.x is not None else None)
    return out


def _key(P: Poly, mask: np.ndarray, lo: float) -> tuple:
    return (P.A.tobytes(), P.b.tobytes(), P.E.tobytes(), P.f.tobytes(), mask.tobytes(), lo, P.A.shape, P.E.shape)


def _stack(P: Poly, cols: np.ndarray, mask: np.ndarray | None = None):
    """Rows and equalities of P over `cols`, as A x <= b (an equality as two rows), without
    repeated rows (conjunctions repeat box sides and invariant rows); with `mask`, also the
    slack mask of the rows kept (equality rows never take slack)."""
    A = np.vstack([P.A[:, cols], P.E[:, cols], -P.E[:, cols]])
    b = np.concatenate([P.b, P.f, -P.f])
    m = np.concatenate([np.zeros(len(P.b), bool) if mask is None else mask, np.zeros(2 * len(P.f), bool)])
    _, keep = np.unique(np.hstack([A, b[:, None], m[:, None]]), axis=0, return_index=True)
    keep.sort()
    return (A[keep], b[keep]) if mask is None else (A[keep], b[keep], m[keep])


def slack_many(queries: list[tuple[Poly, np.ndarray | None, float]]) -> list[tuple[float, np.ndarray] | None]:
    """For each (P, mask, lo) with lo <= 0: max t such that the rows in mask hold with slack t
    (lo <= t <= 1) and the other rows and the equalities hold; (t, a point) or None when P
    is empty.  With an empty mask this is plain feasibility of the closed set.

    Two batched rounds: the least violation of each problem (feasibility, tolerance
    FEAS_TOL), then the slack of the feasible ones with their rows relaxed by that tiny
    violation, so that the second round is feasible by construction.
    """
    out: list = [None] * len(queries)
    todo = []
    for i, (P, mask, lo) in enumerate(queries):
        mask = np.zeros(len(P.b), bool) if mask is None else mask
        if P.false:
            continue
        cols = _columns(P)
        if len(cols) == 0:  # no rows (with_rows drops zero rows): the whole space
            out[i] = (1.0, np.zeros(P.n))
            continue
        key = _key(P, mask, lo)
        if key in STATS.cache:
            out[i] = STATS.cache[key]
        else:
            todo.append((i, P, mask, lo, cols, key))
    # round 1: min s with A x - s <= b
    first = []
    for _, P, _, _, cols, _ in todo:
        A, b = _stack(P, cols)
        k = len(cols)
        first.append((np.r_[np.zeros(k), 1.0], np.hstack([A, -np.ones((len(A), 1))]), b,
                      np.r_[np.full(k, -np.inf), 0.0], np.full(k + 1, np.inf)))
    second, where = [], []
    for item, x in zip(todo, _blocks(first)):
        i, P, mask, lo, cols, key = item
        if x is None or x[-1] > FEAS_TOL:
            STATS.cache[key] = None
            continue
        if not mask.any():
            point = np.zeros(P.n)
            point[cols] = x[:-1]
            out[i] = STATS.cache[key] = (1.0, point)
            continue
        # round 2: max t with A x + t mask <= b + s
        A, b, t = _stack(P, cols, mask)
        k = len(cols)
        second.append((np.r_[np.zeros(k), -1.0], np.hstack([A, t[:, None].astype(float)]), b + x[-1],
                       np.r_[np.full(k, -np.inf), lo], np.r_[np.full(k, np.inf), 1.0]))
        where.append(item)
    for (i, P, _, _, cols, key), x in zip(where, _blocks(second)):
        if x is None:
            STATS.cache[key] = None
            continue
        point = np.zeros(P.n)
        point[cols] = x[:-1]
        out[i] = STATS.cache[key] = (float(x[-1]), point)
    if len(STATS.cache) > 100_000:
        STATS.cache.clear()
    return out


def slack(P: Poly, mask: np.ndarray | None = None, lo: float = 0.0) -> tuple[float, np.ndarray] | None:
    return slack_many([(P, mask, lo)])[0]


def feasible_many(polys: list[Poly]) -> list[np.ndarray | None]:
    """A point of each closed set, or None."""
    return [None if r is None else r[1] for r in slack_many([(P, None, 0.0) for P in polys])]


def feasible(P: Poly) -> np.ndarray | None:
    return feasible_many([P])[0]


@dataclass(frozen=True)
class Extremum:
    value: float | None        # None when unbounded
    point: np.ndarray | None


BIG = 1e9  # box for the value round of maximise_many; the recession round decides unboundedness


def maximise_many(items: list[tuple[np.ndarray, float, Poly]]) -> list[Extremum | None]:
    """max c . x + k over P for each (c, k, P); None when P is empty.

    Batched in three rounds: feasibility; boundedness (max c . d over the recession
    cone A d <= 0, E d = 0, |d| <= 1); and the value, within |x| <= BIG, for the bounded ones.
    """
    out: list = [None] * len(items)
    points = feasible_many([P for _, _, P in items])
    live = [i for i, w in enumerate(points) if w is not None]
    cones, values = [], []
    for i in live:
        c, _, P = items[i]
        cols = _columns(P, c)
        A, _ = _stack(P, cols)
        k = len(cols)
        cones.append((-c[cols], A, np.zeros(len(A)), -np.ones(k), np.ones(k)))
        values.append((-c[cols], *_stack(P, cols), np.full(k, -BIG), np.full(k, BIG)))
    bounded = []
    for i, d in zip(live, _blocks(cones)):
        c, _, P = items[i]
        if d is not None and float(c[_columns(P, c)] @ d) > 1e-9:  # a direction that improves forever
            out[i] = Extremum(None, None)
        else:
            bounded.append(i)
    for i, x in zip(bounded, _blocks([values[live.index(i)] for i in bounded])):
        c, k, P = items[i]
        if x is None:
            continue
        point = np.zeros(P.n)
        point[_columns(P, c)] = x
        out[i] = Extremum(float(c @ point) + k, point)
    return out


# ------------------------------------------------------------------ symbolic shortcuts

def _match(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """M[i, j]: row i of X equals row j of Y (both normalised)."""
    if len(X) == 0 or len(Y) == 0:
        return np.zeros((len(X), len(Y)), bool)
    return np.abs(X[:, None, :] - Y[None, :, :]).max(axis=2) <= TOL


def _btol(b):
    return TOL * np.maximum(1.0, np.abs(b))


def implied_rows(R: np.ndarray, r: np.ndarray, tags, P: Poly) -> np.ndarray:
    """Which rows R x <= r every point of P satisfies, decided from P's rows alone (no LP):
    P has the same row with a smaller offset, an equality that bounds it, or lies in the
    cell the row belongs to."""
    tol = _btol(r)[:, None]
    out = np.array([t is not None and t.cell is not None and t.cell in P.cells for t in tags], bool)
    out |= (_match(R, P.A) & (P.b[None, :] <= r[:, None] + tol)).any(axis=1)
    for sign in (1.0, -1.0):
        out |= (_match(sign * R, P.E) & (sign * P.f[None, :] <= r[:, None] + tol)).any(axis=1)
    return out


def contradicted_rows(R: np.ndarray, r: np.ndarray, P: Poly) -> np.ndarray:
    """Which half-spaces R x <= r an opposite row (or an equality) of P makes disjoint from P."""
    tol = _btol(r)[:, None]
    out = (_match(-R, P.A) & (r[:, None] + P.b[None, :] < -tol)).any(axis=1)
    for sign in (1.0, -1.0):
        out |= (_match(sign * R, P.E) & (sign * P.f[None, :] > r[:, None] + tol)).any(axis=1)
    return out


def pinned(P: Poly) -> np.ndarray:
    """Rows that P holds at equality by construction: a row opposite to another row with the
    same offset (x <= 5 and x >= 5), or parallel to an equality.  Returns a mask over A."""
    m = len(P.b)
    if m == 0:
        return np.zeros(0, bool)
    opp = np.abs(P.A[:, None, :] + P.A[None, :, :]).max(axis=2) <= TOL
    opp &= np.abs(P.b[:, None] + P.b[None, :]) <= _btol(P.b)[:, None]
    out = opp.any(axis=1)
    if len(P.f):
        for sign in (1.0, -1.0):
            par = np.abs(P.A[:, None, :] - sign * P.E[None, :, :]).max(axis=2) <= TOL
            par &= np.abs(P.b[:, None] - sign * P.f[None, :]) <= _btol(P.b)[:, None]
            out |= par.any(axis=1)
    return out


def pinned_rank(P: Poly) -> int:
    """The number of independent directions in which P is pinned (its codimension, as far as
    the rows show it)."""
    M = np.vstack([P.E, P.A[pinned(P)]])
    return int(np.linalg.matrix_rank(M, tol=1e-7)) if len(M) else 0


def interior_many(polys: list[Poly], margin: float = MARGIN) -> list[np.ndarray | None]:
    """For each P, a point with `margin` of slack on every row not pinned (P has positive
    measure within the affine hull its pinned rows and equalities span), or None."""
    res = slack_many([(P, ~pinned(P), 0.0) for P in polys])
    return [None if r is None or r[0] < margin else r[1] for r in res]


def interior_point(P: Poly, margin: float = MARGIN) -> np.ndarray | None:
    return interior_many([P], margin)[0]


# ------------------------------------------------------------------ coverage

@dataclass(frozen=True)
class Query:
    """Is there a point of `base` outside every cover?  interior=True asks for MARGIN of slack
    on base's unpinned rows too (a part of positive measure), False for any point."""

    base: Poly
    covers: tuple[Poly, ...]
    interior: bool = True


def _rows(C: Poly):
    """C's constraints as rows R x <= r (an equality gives two), with their tags."""
    R = np.vstack([C.A, C.E, -C.E])
    r = np.concatenate([C.b, C.f, -C.f])
    return R, r, list(C.tags) + [None] * (2 * len(C.f))


def uncovered_many(queries: list[Query], budget: int = NODE_BUDGET) -> list[np.ndarray | None]:
    """For each query, a point of base at least MARGIN outside every cover (see Query); None
    when the covers cover base, or when the query needs more than `budget` pieces.

    base minus a cover C splits into the pieces "base, and row i of C violated by MARGIN".
    Rows of C that a piece implies, and covers that an opposite row makes disjoint, are
    settled without an LP; the LPs that remain are solved breadth first, all queries'
    pieces of one round in one batch.
    """
    result: list = [None] * len(queries)
    done = [False] * len(queries)
    spent = [0] * len(queries)
    rows: dict[int, tuple] = {}  # id(cover) -> its rows (covers are shared between queries)
    # round 0: is the base itself nonempty?  (Most facets of most cells are not reached.)
    firsts = _leaves([(q, Q.base) for q, Q in enumerate(queries)], queries)
    frontier = [(q, queries[q].base, 0, False) for q, w in enumerate(firsts) if w is not None]
    while frontier:
        leaves, feas, disjoint = [], [], []
        stack = frontier
        frontier = []
        while stack:
            q, piece, k, checked = stack.pop()
            if done[q]:
                continue
            spent[q] += 1
            if spent[q] > budget:
                done[q] = True  # give up: no witness
                continue
            covers = queries[q].covers
            if k == len(covers):
                leaves.append((q, piece))
                continue
            C = covers[k]
            R, r, tags = rows[id(C)] if id(C) in rows else rows.setdefault(id(C), _rows(C))
            if C.false or contradicted_rows(R, r, piece).any():
                stack.append((q, piece, k + 1, False))
                continue
            still = ~implied_rows(R, r, tags, piece)
            if not still.any():
                continue  # C contains the piece
            if still.sum() > 2 and not checked:
                disjoint.append((q, piece, k, C))
                continue
            Ro, ro = R[still], r[still]
            for a, b, dead in zip(Ro, ro, contradicted_rows(-Ro, -ro - MARGIN, piece)):
                if dead:
                    continue
                sub = piece.with_rows([(-a, -b - MARGIN, Tag("outside a cover"))])
                if k + 1 == len(covers):
                    leaves.append((q, sub))
                else:
                    feas.append((q, sub, k + 1))
        for (q, _), w in zip(leaves, _leaves(leaves, queries)):
            if w is not None and not done[q]:
                result[q], done[q] = w, True
        for (q, sub, k), w in zip(feas, feasible_many([sub for _, sub, _ in feas])):
            if w is not None:
                frontier.append((q, sub, k, False))
        for (q, piece, k, _), w in zip(disjoint, feasible_many([piece & C for _, piece, _, C in disjoint])):
            frontier.append((q, piece, k + 1, False) if w is None else (q, piece, k, True))
    return result


def _leaves(items: list[tuple[int, Poly]], queries: list[Query]) -> list[np.ndarray | None]:
    inner = [i for i, (q, _) in enumerate(items) if queries[q].interior]
    outer = [i for i, (q, _) in enumerate(items) if not queries[q].interior]
    out: list = [None] * len(items)
    for i, w in zip(inner, interior_many([items[i][1] for i in inner])):
        out[i] = w
    for i, w in zip(outer, feasible_many([items[i][1] for i in outer])):
        out[i] = w
    return out


def uncovered(base: Poly, covers: list[Poly], interior: bool = True) -> np.ndarray | None:
    return uncovered_many([Query(base, tuple(covers), interior)])[0]
