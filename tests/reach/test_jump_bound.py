"""A path at the jump bound gives UNKNOWN (never SAFE), and the warning names the loop that caused it."""

from hybridc.api import loads
from hybridc.backends.reach import codes as C
from hybridc.backends.reach.verify import UNKNOWN, verify

# Sliding at x = 1: both guards hold there, so the set is handed back and forth at zero dwell while y grows.
SLIDING = """
automaton a {
  var x
  var y
  location up initial { flow x' = 1, y' = 1  invariant x <= 1 }
  location down { flow x' = -1, y' = 1  invariant x >= 1 }
  transition up -> down when x >= 1
  transition down -> up when x <= 1
}
initial: x == 0 & y == 0
forbidden: y >= 100
analysis { horizon = 5, step = 0.1, directions = oct, max_jumps = 30 }
"""


def test_sliding_boundary_hits_the_jump_bound_and_the_warning_names_the_loop():
    """The model is safe (y <= 5 up to the horizon), but the checker cannot close this loop: each round's set
    is not contained in the last (a known limit, docs/reachability.md).  When it can, make this a SAFE test."""
    result = verify(loads(SLIDING, "sliding.ha"))
    assert result.verdict == UNKNOWN
    assert result.outcome.jump_bound_hit >= 1
    names, repeats = result.outcome.jump_bound_cycle
    assert sorted(names) == ["down", "up"] and repeats >= 3
    (warning,) = [w for w in result.warnings if w.code is C.JUMP_BOUND]
    assert "rounds of up -> down -> up" in warning.message or "rounds of down -> up -> down" in warning.message
    assert "hysteresis" in warning.hint

