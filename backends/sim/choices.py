"""The simulator's named choices, shared by the API (runner.py) and the CLI.

A module of its own so that building the CLI's parser does not import the runner, which
loads scipy.integrate (0.4 s of every hybridc command).
"""

SEMANTICS = ("urgent", "may")            # when an enabled guard is taken (docs/simulator.md)
INTEGRATORS = ("auto", "exact", "ivp")   # exact matrix exponentials, solve_ivp, or per location
