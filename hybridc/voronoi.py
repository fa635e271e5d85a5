"""Exact linearisation of Voronoi cells, and cell adjacency, by small LPs.

Cell i of centroids m_1..m_k (in standardised feature space z' = (z - mean) / std) is
{z : |z' - m_i|^2 <= |z' - m_j|^2 for all j} = {z : w_ij . z <= b_ij}, with
w_ij = 2 (m_j - m_i) / std and b_ij = |m_j|^2 - |m_i|^2 + w_ij . mean, intersected with
the box.  Dropping a half-space is only done when an LP shows it is redundant by a
clear margin, so floating point can make the result keep a redundant constraint but
never drop a needed one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hybridc.ir.model import Partition

REDUNDANCY_MARGIN = 1e-7  # relative to the scale of the constraint


@dataclass(frozen=True)
class HalfSpace:
    """w . z <= b over the partition's features z (physical units); `neighbour` None for box sides."""

    w: tuple[float, ...]
    b: float
    neighbour: str | None


def _arrays(p: Partition):
    m = np.array([c for _, c in p.cells], dtype=float)
    n = m.shape[1]
    mean = np.array(p.mean if p.mean is not None else [0.0] * n)
    std = np.array(p.std if p.std is not None else [1.0] * n)
    return m, mean, std


def box_halfspaces(p: Partition) -> list[HalfSpace]:
    out = []
    n = len(p.features)
    for k, (lo, hi) in enumerate(p.box):
        e = [0.0] * n
        e[k] = 1.0
        out.append(HalfSpace(tuple(e), hi, None))
        e = [0.0] * n
        e[k] = -1.0
        out.append(HalfSpace(tuple(e), -lo, None))
    return out


def bisector_halfspaces(p: Partition, i: int) -> list[HalfSpace]:
    m, mean, std = _arrays(p)
    out = []
    for j in range(len(m)):
        if j == i:
            continue
        w = 2.0 * (m[j] - m[i]) / std
        if not np.any(w):
            continue  # a duplicate centroid: the two cells coincide (the linter reports it)
        b = float(m[j] @ m[j] - m[i] @ m[i] + w @ mean)
        out.append(HalfSpace(tuple(float(x) for x in w), b, p.cells[j][0]))
    return out


def _lp_max(c: np.ndarray, A: np.ndarray, b: np.ndarray, bounds) -> float | None:
    """max c.z subject to A z <= b and the box; None when infeasible."""
    from scipy.optimize import linprog  # imported when needed: it costs 0.4 s of every CLI start

    res = linprog(-c, A_ub=A if len(A) else None, b_ub=b if len(b) else None, bounds=bounds, method="highs")
    if res.status == 2:
        return None
    if res.status != 0:
        return np.inf  # unbounded or failed: treat as not redundant
    return float(-res.fun)


@lru_cache(maxsize=4096)
def _cell(p: Partition, i: int) -> tuple[tuple[HalfSpace, ...], bool]:
    hs = bisector_halfspaces(p, i)
    bounds = list(p.box)
    if not hs:
        return (), True
    A = np.array([h.w for h in hs])
    b = np.array([h.b for h in hs])
    if _lp_max(np.zeros(A.shape[1]), A, b, bounds) is None:
        return (), False  # the cell does not meet the box
    keep = []
    for k, h in enumerate(hs):
        others = [j for j in range(len(hs)) if j != k]
        top = _lp_max(A[k], A[others], b[others], bounds)
        scale = max(1.0, abs(h.b), float(np.abs(A[k]).sum()))
        if top is not None and top <= h.b - REDUNDANCY_MARGIN * scale:
            continue
        keep.append(h)
    return tuple(keep), True


def cell_halfspaces(p: Partition, cell: str) -> tuple[list[HalfSpace], bool]:
    """The irredundant bisector half-spaces of a cell plus the box; False when the cell is empty in the box."""
    i = p.cell_names().index(cell)
    hs, nonempty = _cell(p, i)
    return list(hs) + box_halfspaces(p), nonempty


def neighbours(p: Partition, cell: str) -> list[str]:
    """Cells sharing a facet of positive area with `cell` inside the box.

    For each irredundant bisector w.z <= b of the cell, the facet {w.z = b} within the
    cell has positive (n-1)-dimensional area when a point on it keeps every other
    constraint strictly slack by some t > 0: one LP maximising t.
    """
    from scipy.optimize import linprog

    hs, nonempty = cell_halfspaces(p, cell)
    if not nonempty:
        return []
    out = []
    bis = [h for h in hs if h.neighbour is not None]
    for h in bis:
        others = [g for g in hs if g is not h and g.w != h.w]
        n = len(h.w)
        # variables (z, t): maximise t s.t. g.z + t*|g| <= g.b for others, h.z == h.b
        c = np.zeros(n + 1)
        c[-1] = -1.0
        A = np.array([list(g.w) + [float(np.linalg.norm(g.w))] for g in others]) if others else None
        b = np.array([g.b for g in others]) if others else None
        res = linprog(c, A_ub=A, b_ub=b, A_eq=np.array([list(h.w) + [0.0]]), b_eq=[h.b],
                      bounds=[(None, None)] * n + [(0, 1)], method="highs")
        if res.status == 0 and -res.fun > 1e-9:
            out.append(h.neighbour)
    return sorted(set(out), key=p.cell_names().index)
