"""Event detection: guaranteed first crossings, including dips between sample points."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridc.api import loads
from hybridc.backends.sim import simulate
from hybridc.backends.sim.engine import AffineFlow, K
from hybridc.backends.sim.events import (
    _UNSURE,
    degree_len,
    first_all,
    first_root,
    first_root_quadratic,
    horner,
    lower_bounds_and_tails,
    scaled_lower_bound,
    shift,
)


def _poly(coeffs):
    c = np.zeros(K + 1)
    c[:len(coeffs)] = coeffs
    return c


def _at(c, s: float) -> float:
    """p(s) by the compiled Horner evaluation the searches use."""
    c = np.asarray(c, dtype=float)
    return horner(c, len(c), s)


def test_first_root_of_a_transversal_crossing_is_accurate():
    c = _poly([1.0, -2.0])  # 1 - 2 s
    r = first_root(c, 0.0, 1.0, 0.0, 0.0)
    assert r == pytest.approx(0.5, abs=1e-13)
    assert 1 - 2 * r <= 0.0  # the returned point satisfies the constraint


def test_first_root_finds_a_dip_between_the_ends():
    # p(s) = (s - 0.5)^2 - 1e-8: positive at both ends and at any grid coarser than 2e-4
    c = _poly([0.25 - 1e-8, -1.0, 1.0])
    r = first_root(c, 0.0, 1.0, 0.0, 0.0)
    assert r == pytest.approx(0.5 - 1e-4, abs=1e-12)


def test_first_root_ignores_a_tangency_that_stays_positive():
    c = _poly([0.25 + 1e-12, -1.0, 1.0])
    assert first_root(c, 0.0, 1.0, 0.0, 0.0) is None


def test_first_root_takes_the_first_of_several():
    # -(s - 0.2)(s - 0.4)(s - 0.8): positive at 0, negative on (0.2, 0.4), positive on (0.4, 0.8)
    roots = np.array([0.2, 0.4, 0.8])
    coeffs = np.poly(roots)[::-1] * -1.0
    r = first_root(_poly(coeffs), 0.0, 1.0, 0.0, 0.0)
    assert r == pytest.approx(0.2, abs=1e-12)


@given(st.floats(0.05, 0.95), st.floats(1e-9, 1e-3))
def test_first_root_never_misses_a_narrow_dip(center, depth):
    c = _poly([center ** 2 - depth, -2 * center, 1.0])
    r = first_root(c, 0.0, 1.0, 0.0, 0.0)
    assert r == pytest.approx(center - math.sqrt(depth), abs=1e-10)


@given(st.floats(1e-6, 17.0), st.floats(-10.0, -1e-6), st.floats(-1.0, 1.0))
def test_first_root_is_accurate_on_long_and_short_intervals(root, slope, curve):
    # a decreasing crossing anywhere in a scan interval: the root to 1e-14 s (plus rounding), p <= 0 there
    hi = 2 * root
    c = _poly([-slope * root - curve * root ** 2, slope, curve])
    if any(_at(c, s) <= 0.0 for s in np.linspace(0.0, 0.999 * root, 50)) or _at(c, hi) > 0:
        return  # not a first crossing at `root` (the parabola turns first)
    r = first_root(c, 0.0, hi, 0.0, 0.0)
    assert r == pytest.approx(root, abs=3e-14)  # XTOL + 4 eps r, and rounding
    assert _at(c, r) <= 0.0


@pytest.mark.parametrize("a", [1e-13, 0.37, 5.0])
def test_shift_reexpands_the_polynomial_exactly(a):
    rng = np.random.default_rng(3)
    c = rng.normal(size=K + 1) / np.array([math.factorial(j) for j in range(K + 1)])
    q = np.empty(K + 1)
    shift(c, K + 1, a, q)
    for s in (0.0, 0.1, 0.4):
        assert _at(q, s) == pytest.approx(_at(c, a + s), rel=1e-13, abs=1e-13)
    low = np.array([0.5, -1.0, 0.25, 0.0])  # a low-degree row: its degree is what is searched
    assert degree_len(low) == 3
    q3 = np.full(4, np.nan)
    shift(low, 3, a, q3)
    assert q3[:3] == pytest.approx([_at(low, a), -1.0 + 0.5 * a, 0.25], rel=1e-14, abs=1e-15)
    assert np.isnan(q3[3])  # only the first n coefficients are written


def test_first_root_of_a_low_degree_row_matches_the_closed_form():
    # 1 - 3 s + s^2 (a kinematic row: exact quadratic), first root (3 - sqrt 5) / 2
    r = first_root(_poly([1.0, -3.0, 1.0]), 0.0, 2.0, 0.0, 0.0)
    assert r == pytest.approx((3 - math.sqrt(5)) / 2, abs=1e-14)


def test_a_parabola_is_solved_in_closed_form_and_agrees_with_the_search():
    # exact rows (no tail) of degree <= 2 take the closed form; a tail sends the same row through
    # the general bounded search, which is the reference
    cases = [([1.0, -3.0, 1.0], 0.0, 2.0),          # two roots: the smaller one
             ([0.04 - 1e-6, -0.4, 1.0], 0.0, 1.0),   # a dip 1e-6 deep and 2e-3 s wide around 0.2
             ([1.0, 1.0, -1.0], 0.0, 3.0),           # opening downwards: the larger root
             ([2.0, -0.5], 0.0, 10.0)]                # a line
    for cl, lo, hi in cases:
        got = first_root_quadratic(cl, lo, hi)
        assert got is not _UNSURE and got is not None
        assert got == pytest.approx(first_root(_poly(cl), lo, hi, 1e-300, 1e-300), abs=1e-13)
        assert _at(cl, got) <= 0.0 < _at(cl, got - 1e-12)


@given(st.floats(-2.0, 2.0), st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(0.0, 0.5), st.floats(0.6, 3.0))
def test_the_closed_form_never_misses_a_root_the_search_finds(c0, c1, c2, lo, hi):
    cl = [c0, c1, c2]
    if not _at(cl, lo) > 1e-6:
        return  # first_root starts where the row is positive (and the reference search needs a
        # row clear of its tail bound, or it subdivides the whole interval down to T_MIN)
    got = first_root(_poly(cl), lo, hi, 0.0, 0.0)
    ref = first_root(_poly(cl), lo, hi, 1e-300, 1e-300)
    if ref is None:
        assert got is None
    else:  # both to well within the simulator's 1e-9 s (the search resolves to T_MIN = 1e-11 s)
        assert got == pytest.approx(ref, abs=1e-10)
        assert _at(cl, got) <= 0.0


def test_a_dip_shallower_than_the_margin_is_left_to_the_search():
    # the vertex value 1e-15 above 0: too close to call from values, so the general search decides
    assert first_root_quadratic([0.25 + 1e-15, -1.0, 1.0], 0.0, 1.0) is _UNSURE
    assert first_root_quadratic([0.25 + 1e-6, -1.0, 1.0], 0.0, 1.0) is None  # clearly above 0
    assert first_root_quadratic([0.25 - 1e-6, -1.0, 1.0], 0.0, 1.0) == pytest.approx(0.5 - 1e-3, abs=1e-12)


def test_lower_bounds_and_their_rescaled_form_bound_the_polynomial():
    rng = np.random.default_rng(4)
    C = rng.normal(size=(6, K + 1)) / np.array([math.factorial(j) for j in range(K + 1)])
    h = 3.0
    lb, cubic = lower_bounds_and_tails(C, h, np.full(6, 1e-15))
    for d in (h, 1.0, 0.05):
        for q, lb_h, cu in zip(C.tolist(), lb.tolist(), cubic.tolist(), strict=True):
            low = min(_at(q, s) for s in np.linspace(0.0, d, 201))
            assert low >= lb_h  # the bound on [0, h] holds on any [0, d] inside it
            assert low >= scaled_lower_bound(q[0], q[1], q[2], d, (d / h) ** 3 * cu, 1e-15)


def test_first_all_waits_for_the_last_row():
    a = _poly([1.0, -2.0])        # <= 0 from 0.5
    b = _poly([0.3, -1.0])        # <= 0 from 0.3
    c = _poly([-0.1, 0.25])       # <= 0 until 0.4: the conjunction is false from 0.4 to 0.5 ...
    assert first_all(np.array([a, b]), 0.0, 1.0, np.zeros(2), np.zeros(2)) == pytest.approx(0.5)
    assert first_all(np.array([a, b, c]), 0.0, 1.0, np.zeros(3), np.zeros(3)) is None


def test_affine_flow_matches_the_matrix_exponential():
    from scipy.linalg import expm

    M = np.array([[0.0, 1.0, 0.0], [-4.0, -0.1, 1.0], [0.0, 0.0, 0.0]])
    flow = AffineFlow(M)
    z0 = np.array([1.0, 0.0, 1.0])
    adv = flow.advance(0.0, z0, 7.3, [], np.arange(0, 7.3, 0.1))
    assert adv.t == 7.3
    np.testing.assert_allclose(adv.z, expm(M * 7.3) @ z0, rtol=1e-12, atol=1e-13)
    samples = np.vstack(adv.sample_z)
    for t, z in zip(np.concatenate(adv.sample_t), samples, strict=True):
        np.testing.assert_allclose(z, expm(M * t) @ z0, rtol=1e-11, atol=1e-12)


DIP = """
param w = 2
param amp = 1.0000001
automaton osc {
  var x
  var y
  location spin initial { flow x' = w * y, y' = -w * x }
  location hit { }
  transition spin -> hit when x >= 1
}
initial: x == 0 & y == amp
"""


def test_a_crossing_that_dips_in_and_out_between_samples_is_found():
    # x = amp sin(w t) exceeds 1 only for 4.5e-4 s around each peak
    net = loads(DIP, "dip.ha")
    tr = simulate(net, horizon=4.0, dt=0.1)
    (jump,) = tr.jumps
    t_peak = math.pi / 4  # x = amp sin(w t) peaks at w t = pi / 2
    half = math.acos(1 / 1.0000001) / 2
    assert jump.time == pytest.approx(t_peak - half, abs=1e-9)
    # a grid of the output step would have missed it: x < 1 at every sample
    grid = np.arange(0, 4.0, 0.1)
    assert np.all(1.0000001 * np.sin(2 * grid) < 1)


def test_a_row_repeated_within_a_watch_is_searched_once_with_the_same_result():
    # a guard and its target's invariant often share a row; the stack keeps one copy per watch
    from hybridc.backends.sim.engine import Stack, Watch
    from hybridc.backends.sim.model import Row

    M = np.array([[0.0, 1.0, 0.0], [-4.0, -0.1, 1.0], [0.0, 0.0, 0.0]])  # a damped oscillator
    flow = AffineFlow(M)
    z0 = np.array([1.0, 0.0, 1.0])
    x_low = Row("x <= 0", lambda z: z[0], np.array([1.0, 0.0, 0.0]))
    y_up = Row("y >= 0.3", lambda z: 0.3 - z[1], np.array([0.0, -1.0, 0.3]))

    def watch(rows):
        return Watch("all", rows, 1.0, np.zeros(len(rows)), ("guard", 0), slack=np.full(len(rows), 1e-9))

    once, twice = [watch([x_low, y_up])], [watch([x_low, y_up, x_low])]
    st_once, st_twice = Stack(once), Stack(twice)
    assert st_twice.W.shape[0] == 2 and st_twice.spans == [(0, 2)]
    a = flow.advance(0.0, z0, 10.0, once, np.array([]), st_once)
    b = flow.advance(0.0, z0, 10.0, twice, np.array([]), st_twice)
    assert a.hits == b.hits == [0] and 0.0 < b.t < 10.0
    assert b.t == pytest.approx(a.t, abs=1e-13)
    assert x_low.value(b.z) <= 1e-9 and y_up.value(b.z) <= 1e-9  # the conjunction holds there


def test_the_earliest_watch_fires_whatever_the_order_of_the_search():
    # the scan searches the likeliest first watch first; the answer must not depend on that guess
    from hybridc.backends.sim.engine import Stack, Watch
    from hybridc.backends.sim.model import Row

    M = np.array([[0.0, 1.0, 0.0], [-4.0, -0.1, 1.0], [0.0, 0.0, 0.0]])
    flow = AffineFlow(M)
    z0 = np.array([1.0, 0.0, 1.0])
    rows = {c: Row(f"x <= {c}", lambda z, c=c: z[0] - c, np.array([1.0, 0.0, -c])) for c in (0.9, 0.5, 0.0)}

    def first(order):
        watches = [Watch("all", [rows[c]], 1.0, np.zeros(1), ("guard", i), slack=np.full(1, 1e-9))
                   for i, c in enumerate(order)]
        adv = flow.advance(0.0, z0, 10.0, watches, np.array([]), Stack(watches))
        return adv.t, [watches[k].tag[1] for k in adv.hits]

    for order in ((0.9, 0.5, 0.0), (0.0, 0.5, 0.9), (0.5, 0.0, 0.9)):
        t, (k,) = first(order)
        assert order[k] == 0.9  # x falls from 1: x <= 0.9 first
        assert flow.state_at(z0, t)[0] == pytest.approx(0.9, abs=1e-12)


def _dip(a: float, c: float, d: float, e: float) -> list[float]:
    """a (s - c)^2 - d + e s^3: a dip about d deep around s = c (a shallow one is easy to miss)."""
    return [a * c * c - d, -2.0 * a * c, a, e]


_ROW = st.one_of(st.lists(st.floats(-3.0, 3.0, allow_subnormal=False), min_size=1, max_size=5),
                 st.builds(_dip, st.floats(0.1, 3.0), st.floats(0.0, 4.0), st.floats(1e-8, 0.1), st.floats(-0.1, 0.1)))
_WATCH = st.tuples(st.booleans(), st.lists(_ROW, min_size=1, max_size=3))


@settings(max_examples=300, deadline=None)
@given(st.lists(_WATCH, min_size=1, max_size=3), st.floats(0.1, 4.0))
def test_scan_fires_no_later_than_the_true_first_firing_and_every_hit_holds(watches, h):
    # the compiled scan against a reference: each row's value at a grid and at every root and
    # critical point of every row (where a dip is deepest, and where a conjunction can start), so no
    # watch that truly fires (by more than 1e-13) can be missed by the reference; the scan must not
    # fire later, and every watch it reports must hold there
    from hybridc.backends.sim.events import scan

    rows, spans, is_all = [], [], []
    for kind_all, polys in watches:
        spans.append((len(rows), len(rows) + len(polys)))
        is_all.append(kind_all)
        rows += [_poly(p) for p in polys]
    C, n = np.array(rows), len(rows)
    zero = np.zeros(n)
    lb, cubic = lower_bounds_and_tails(C, h, zero)
    best, hits = scan(np.array(spans, dtype=np.int64), np.array(is_all), zero, zero, C, lb, h, zero, zero, cubic)

    points = set(np.linspace(0.0, h, 401).tolist())
    for c in C:
        p = np.polynomial.Polynomial(c).trim(tol=1e-100)  # (a reference: only where to look)
        for r in np.concatenate([p.roots(), p.deriv().roots()]) if p.degree() > 0 else []:
            if abs(r.imag) < 1e-9 and 0.0 <= r.real <= h:
                points.update(x for x in (r.real, r.real + 1e-12, r.real - 1e-12) if 0.0 <= x <= h)

    def fires(k, s, tol):
        vals = [_at(C[i], s) for i in range(*spans[k])]
        return all(v <= tol for v in vals) if is_all[k] else any(v <= tol for v in vals)

    truly = [s for s in sorted(points) if any(fires(k, s, -1e-13) for k in range(len(spans)))]
    if truly:
        assert best <= truly[0] + 1e-10
    if math.isinf(best):
        assert not truly and len(hits) == 0
        return
    assert 0.0 <= best <= h and len(hits) > 0
    for k in hits.tolist():
        assert fires(k, best, 1e-9)
