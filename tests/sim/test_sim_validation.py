"""The exact integrator against solve_ivp (rtol 1e-10) on every bundled affine model."""

from pathlib import Path

import numpy as np
import pytest

from hybridc.backends.sim import prepare, simulate

MODELS = sorted((Path(__file__).resolve().parents[2] / "models").rglob("*.ha"))


def _affine(path):
    sm = prepare(path)
    return sm if all(loc.affine for loc in sm.locations) else None


def _compare(sm, horizon, inputs):
    a = simulate(sm, horizon=horizon, inputs=inputs)
    b = simulate(sm, horizon=horizon, inputs=inputs, integrator="ivp", rtol=1e-10, atol=1e-12)
    assert a.status == b.status
    assert [(e.kind, e.name) for e in a.events] == [(e.kind, e.name) for e in b.events]
    for x, y in zip(a.events, b.events, strict=True):
        assert x.time == pytest.approx(y.time, abs=1e-6)
    ga, gb = a.grid_rows(), b.grid_rows()
    assert len(ga) == len(gb)
    np.testing.assert_allclose(a.times[ga], b.times[gb], rtol=0, atol=1e-12)
    va, vb = a.values[ga], b.values[gb]
    assert np.all(np.abs(va - vb) <= 1e-6 * np.maximum(1.0, np.abs(vb)))
    return a


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_exact_agrees_with_solve_ivp(path):
    sm = _affine(path)
    if sm is None:
        # not affine: nothing exact to compare, but the simulator must fall back to solve_ivp and say so
        trace = simulate(prepare(path), horizon=1.0)
        assert set(trace.integrators.values()) == {"solve_ivp (DOP853)"}
        return
    horizon = min(sm.net.analysis.horizon or 60.0, 60.0)
    _compare(sm, horizon, None)
    if sm.inputs:  # random piecewise-constant inputs exercise input changes and projections
        _compare(sm, horizon, {u: "random:seed=5,dwell=3" for u in sm.inputs
                               if all(np.isfinite(sm.input_bounds[u]))})


def test_the_comparison_sees_events():
    acc = [p for p in MODELS if p.name == "highway_pd_bd.ha"]
    assert acc, "models/acc/highway_pd_bd.ha is part of the repository"
    tr = _compare(prepare(acc[0]), 60.0, {"a_l": "brake:at=5"})
    assert len(tr.jumps) > 10
