"""Small models with known verdicts (closed forms in the docstrings of the tests that use them)."""

LEADER = """
automaton leader {
  var x_l
  var v_l
  input a_l in [-4, 0]
  location road initial {
    flow x_l' = v_l, v_l' = a_l
    invariant v_l >= {v_min}
  }
}
"""

BRAKING_LEADER = LEADER.replace("{v_min}", "0") + """
automaton follower {
  var x_f
  var v_f
  location cruise initial { flow x_f' = v_f, v_f' = 0 }
}
system s = leader || follower
initial: x_l == 40 & v_l == 20 & x_f == 0 & v_f == 20
forbidden: x_l - x_f <= 0
analysis { horizon = 8, step = 0.05, directions = oct }
"""

SLOW_FOLLOWER = LEADER.replace("{v_min}", "15") + """
automaton follower {
  var x_f
  var v_f
  location cruise initial { flow x_f' = v_f, v_f' = 0 }
}
system s = leader || follower
initial: x_l == 40 & 15 <= v_l <= 20 & x_f == 0 & v_f == 10
forbidden: x_l - x_f <= 0
analysis { horizon = 20, step = 0.1, directions = oct }
"""


def braking_car(x_obs: float, x0_hi: float = 0.0) -> str:
    """A car braking at -2 from 6 m/s stops after 9 m (at t = 3); the obstacle is at x_obs."""
    return f"""
param x_obs = {x_obs!r}
automaton car {{
  var x
  var v
  location brake initial {{
    flow x' = v, v' = -2
    invariant v >= 0
  }}
}}
initial: 0 <= x <= {x0_hi!r} & v == 6
forbidden: x >= x_obs
analysis {{ horizon = 5, step = 0.05, directions = box }}
"""


def clocked_way_out(x_forbidden: float) -> str:
    """x drifts in [-1, 1]; a clock opens a way out after 50 s into `away`, where x grows by 1 a second (to at
    most 51 before the horizon).  The clock keeps growing, so no later set lies inside an earlier one."""
    return f"""
automaton a {{
  var x
  clock c
  input u in [-1, 1]
  location roam initial {{ flow x' = u  invariant -1 <= x & x <= 1 & c <= 80 }}
  location away {{ flow x' = 1 }}
  transition roam -> away when c >= 50
}}
initial: x == 0 & c == 0
forbidden: x >= {x_forbidden!r}
analysis {{ horizon = 100, step = 0.1, directions = oct }}
"""
