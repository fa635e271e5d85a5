"""A batch's rows are its runs' rows alone, whatever the workers and chunks."""

import math
from pathlib import Path

import numpy as np
import pytest

from hybridc.api import loads
from hybridc.backends.sim import prepare
from hybridc.backends.sim.batch import run_batch, run_one

MODELS = Path(__file__).resolve().parents[2] / "models"

BALL = """
param g = 9.81
automaton ball {
  var x
  var v
  location flying initial {
    flow x' = v, v' = -g
    invariant x >= 0
  }
  transition flying -> flying when x <= 0 & v <= 0 do v := -0.75 * v
}
initial: 5 <= x & x <= 10 & v == 0
"""


def _model(name):
    path = MODELS / name
    return prepare(path)


def assert_same_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k, x in ra.items():
            y = rb[k]
            both_nan = isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)
            assert both_nan or x == y, (ra["run"], k)  # the same computation: bit for bit


@pytest.mark.parametrize("name", ["acc/highway_smoha_hit.ha", "acc/highway_pd_hit.ha", "moha/m_moha_bd.ha"])
def test_batch_rows_are_the_runs_alone_whatever_the_workers(name):
    sm = _model(name)
    settings = {"horizon": 30.0}
    alone = [run_one(sm, i, 3, {}, {}, settings, "random") for i in range(24)]
    assert_same_rows(alone, run_batch(sm, 24, 3, settings=settings, jobs=1))
    assert_same_rows(alone, run_batch(sm, 24, 3, settings=settings, jobs=2))
    # the runs took different location sequences
    assert len({r["jumps"] for r in alone}) > 1


def test_a_batch_of_zeno_runs_stops_each_run_like_alone():
    sm = prepare(loads(BALL, "ball.ha"))
    settings = {"horizon": 20.0}
    rows = run_batch(sm, 10, 5, settings=settings, jobs=2, default=None)
    assert {r["status"] for r in rows} == {"zeno"}
    assert_same_rows([run_one(sm, i, 5, {}, {}, settings, None) for i in range(10)], rows)
    # different drop heights: the runs' bounce times differ, the first one is sqrt(2 x0 / g)
    x0 = np.array([r["init_x"] for r in rows])
    assert len(set(x0.round(6))) == 10
