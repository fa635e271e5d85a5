"""The reach-set figure: x_l vs t, x_f vs t and x_l vs x_f, drawn from the certified template polyhedra.

Every drawn region contains the projection of a computed set (so of every reachable state):

- a step's set is {x : D x <= omega}; its projection onto two coordinates (i, j) lies in the
  polygon cut out of its box by the template rows that only involve i and j (each such row
  holds for every point of the set).  With the global time in the state, (x_i, t) polygons
  come from the rows in x_i and tau (box, octagon, the rate directions x_i - c tau);
- when the positions were divided out (symmetry.py: both become `x_f - x_l`), x_l is
  recovered from its flow x_l' = v_l: at time t it lies in x_l(0) + [int_0^t v_lo, int_0^t v_hi],
  with v_lo / v_hi the least / largest certified v_l over the steps that cover each instant
  (every state at that instant is in one of them); x_f = x_l + (x_f - x_l) per step, and in the
  x_l vs x_f panel each time bin is the parallelogram {x_l in its interval, x_f - x_l in its interval},
  the gap's interval being the hull over every step's (t, x_f - x_l) polygon in that bin.

What is drawn is the sets the search computed.  A successor dropped because it is contained (up to the
global time) in an earlier set of its location is a time-shifted copy of states already drawn, and is not
drawn again at its later time, nor is the rest of a flowpipe stopped inside an explored set; so the panels
over t show the explored sets, which at a given instant need not include every state reachable then (the
SAFE proof does not need them to).
"""

from __future__ import annotations

import io

import numpy as np

from .problem import TIME


def polygon(D: np.ndarray, omega: np.ndarray, i: int, j: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Vertices (k x 2) of a polygon containing the projection of {D x <= omega} onto (x_i, x_j)."""
    pts = np.array([[lo[i], lo[j]], [hi[i], lo[j]], [hi[i], hi[j]], [lo[i], hi[j]]], dtype=float)
    others = np.ones(D.shape[1], dtype=bool)
    others[[i, j]] = False
    for d, w in zip(D, omega):
        if others.any() and np.any(d[others] != 0):
            continue
        a = np.array([d[i], d[j]])
        if not a.any() or not np.isfinite(w):
            continue
        pts = _clip(pts, a, float(w))
        if len(pts) == 0:
            break
    return pts


def _clip(pts: np.ndarray, a: np.ndarray, b: float) -> np.ndarray:
    """Sutherland-Hodgman: the part of a convex polygon with a . p <= b (outward by a relative hair, so that
    rounding in the drawing never cuts into the set)."""
    b = b + 1e-9 * (abs(b) + np.abs(a) @ np.abs(pts).max(axis=0) + 1.0)
    out = []
    n = len(pts)
    for k in range(n):
        p, q = pts[k], pts[(k + 1) % n]
        fp, fq = a @ p - b, a @ q - b
        if fp <= 0:
            out.append(p)
        if (fp < 0 < fq) or (fq < 0 < fp):
            out.append(p + (q - p) * (fp / (fp - fq)))
    return np.array(out) if out else np.zeros((0, 2))


class _Positions:
    """x_l (and x_f) recovered from a quotient whose pivot is x_l and whose flow is x_l' = v_l everywhere."""

    def __init__(self, problem, records, tau: int):
        self.ok = False
        names = problem.names
        lifts = problem.lifts
        if len(lifts) != 1 or "v_l" not in names or "x_f - x_l" not in names:
            return
        pivot, _w, orig, initial = lifts[0]
        if orig[pivot] != "x_l" or not _flow_is(problem.source, "x_l", "v_l"):
            return
        from .lp import Polytope

        lo0, hi0 = np.inf, -np.inf
        for _loc, rows in initial:
            try:
                lo, hi = Polytope(rows.G, rows.g).box()
            except Exception:  # an unbounded / odd initial set: no recovery, the generic panels are drawn
                return
            lo0, hi0 = min(lo0, lo[pivot]), max(hi0, hi[pivot])
        iv = names.index("v_l")
        # the instants where some step starts or ends; on each piece between two of them, v_l is within
        # the least lower / largest upper bound of the steps that overlap it
        spans = np.array([[r.lo[tau], r.hi[tau]] for r in records])
        grid = np.unique(np.concatenate([spans.ravel(), [0.0]]))
        grid = grid[grid >= 0.0]
        vlo = np.full(len(grid) - 1, np.inf)
        vhi = np.full(len(grid) - 1, -np.inf)
        for (a, b), r in zip(spans, records):
            k0 = np.searchsorted(grid, a, side="right") - 1
            k1 = np.searchsorted(grid, b, side="left")
            k0 = max(k0, 0)
            vlo[k0:k1] = np.minimum(vlo[k0:k1], r.lo[iv])
            vhi[k0:k1] = np.maximum(vhi[k0:k1], r.hi[iv])
        if not (np.all(np.isfinite(vlo)) and np.all(np.isfinite(vhi))):
            return  # a gap in time that no step covers (nothing reachable there): draw the generic panels
        dt = np.diff(grid)
        self.t = grid
        self.lo = lo0 + np.concatenate([[0.0], np.cumsum(vlo * dt)]) * (1 - 1e-12) - 1e-9 * (1 + abs(lo0))
        self.hi = hi0 + np.concatenate([[0.0], np.cumsum(vhi * dt)]) * (1 + 1e-12) + 1e-9 * (1 + abs(hi0))
        self.iq = names.index("x_f - x_l")
        self.ok = True

    def xl(self, a: float, b: float) -> tuple[float, float]:
        """Bounds of x_l over the instants [a, b] (the envelopes are piecewise linear: ends and inner nodes)."""
        inner = (self.t > a) & (self.t < b)
        lo = min(float(np.interp(a, self.t, self.lo)), float(np.interp(b, self.t, self.lo)),
                 float(self.lo[inner].min(initial=np.inf)))
        hi = max(float(np.interp(a, self.t, self.hi)), float(np.interp(b, self.t, self.hi)),
                 float(self.hi[inner].max(initial=-np.inf)))
        return lo, hi

    def slices(self, poly: np.ndarray, width: float):
        """(a, b, q_lo, q_hi) over time slices of a polygon in (t, x_f - x_l)."""
        a0, b0 = poly[:, 0].min(), poly[:, 0].max()
        k = max(1, min(8, int(np.ceil((b0 - a0) / width))))
        edges = np.linspace(a0, b0, k + 1)
        for a, b in zip(edges[:-1], edges[1:]):
            piece = _clip(_clip(poly, np.array([-1.0, 0.0]), -a), np.array([1.0, 0.0]), b)
            if len(piece):
                yield a, b, piece[:, 1].min(), piece[:, 1].max()


def _flow_is(net, var: str, rate: str) -> bool:
    from hybridc import expr as E

    for aut in net.automata.values():
        if var not in aut.variables:
            continue
        for loc in aut.locations:
            rhs = loc.flow.get(var)
            if rhs is None or not isinstance(rhs, E.Name) or rhs.id != rate:
                return False
        for _tid, tr in aut.transitions():
            if var in tr.reset:
                return False
        return True
    return False


def figure(r, path: str) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    p, out = r.problem, r.outcome
    names = p.names
    recs = out.records if out else []
    tau = names.index(TIME) if TIME in names else None
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    style = {"facecolors": "tab:blue", "edgecolors": "tab:blue", "linewidths": 0.2, "alpha": 0.35}
    pos = _Positions(p, recs, tau) if (recs and tau is not None) else None
    if pos is not None and pos.ok:
        iq = pos.iq
        axes[0].fill_between(pos.t, pos.lo, pos.hi, color="tab:blue", alpha=0.35, lw=0)
        # the gap coordinate per time bin: the least / largest over every step slice that overlaps the bin (a hull
        # of their union, so still a superset); x_l over the bin from the recovered envelope
        t_end = max(float(pos.t[-1]), 1e-9)
        edges = np.linspace(0.0, t_end, min(600, max(2, int(t_end / r.step) + 1)) + 1)
        q_lo = np.full(len(edges) - 1, np.inf)
        q_hi = np.full(len(edges) - 1, -np.inf)
        for s in recs:
            tq = polygon(out.templates[s.loc], s.omega, tau, iq, s.lo, s.hi)
            if not len(tq):
                continue
            for a, b, q0, q1 in pos.slices(tq, r.step):
                k0 = max(int(np.searchsorted(edges, a, side="right")) - 1, 0)
                k1 = max(int(np.searchsorted(edges, b, side="left")), k0 + 1)
                q_lo[k0:k1] = np.minimum(q_lo[k0:k1], q0)
                q_hi[k0:k1] = np.maximum(q_hi[k0:k1], q1)
        xf, xlxf = [], []
        for k in np.nonzero(np.isfinite(q_lo))[0]:
            a, b = edges[k], edges[k + 1]
            l0, l1 = pos.xl(a, b)
            q0, q1 = q_lo[k], q_hi[k]
            xf.append([(a, l0 + q0), (b, l0 + q0), (b, l1 + q1), (a, l1 + q1)])
            xlxf.append([(l0 + q0, l0), (l0 + q1, l0), (l1 + q1, l1), (l1 + q0, l1)])  # (x_f, x_l)
        axes[1].add_collection(PolyCollection(xf, **style))
        axes[2].add_collection(PolyCollection(xlxf, **style))
        ylabels = ("x_l", "x_f")
        xy = ("x_f", "x_l")
    else:
        i, j = (names.index("x_l"), names.index("x_f")) if {"x_l", "x_f"} <= set(names) else (0, min(1, len(names) - 1))
        for ax, k in ((axes[0], i), (axes[1], j)):
            if tau is not None:
                polys = [polygon(out.templates[s.loc], s.omega, tau, k, s.lo, s.hi) for s in recs]
            else:
                polys = [np.array([(s.t_lo, s.lo[k]), (s.t_hi, s.lo[k]), (s.t_hi, s.hi[k]), (s.t_lo, s.hi[k])])
                         for s in recs]
            ax.add_collection(PolyCollection([q for q in polys if len(q)], **style))
        polys = [polygon(out.templates[s.loc], s.omega, j, i, s.lo, s.hi) for s in recs]
        axes[2].add_collection(PolyCollection([q for q in polys if len(q)], **style))
        ylabels = (names[i], names[j])
        xy = (names[j], names[i])
    for ax, lab in zip(axes[:2], ylabels):
        ax.autoscale()
        ax.set_xlabel("t [s]")
        ax.set_ylabel(lab)
    axes[2].autoscale()
    if xy == ("x_f", "x_l"):
        lo, hi = axes[2].get_xlim()
        axes[2].plot([lo, hi], [lo, hi], "r--", lw=1, label="x_l = x_f (collision)")
        axes[2].legend(loc="best")
    axes[2].set_xlabel(xy[0])
    axes[2].set_ylabel(xy[1])
    attempt = f"step {r.step:g} s" if r.step else ""
    fig.suptitle(f"{r.model}: {r.verdict} — certified reach sets ({attempt}, {len(recs)} flowpipe steps)")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=path.rsplit(".", 1)[-1] if "." in path else "png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
