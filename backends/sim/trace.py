"""A simulation run as numpy arrays: times, values, locations, events; dense output; CSV.

Rows are the output grid (every `dt` seconds) plus two rows per jump (the state just
before it, carrying the event's name, and the state just after it, in the new location)
and one row per other event (forbidden set entered, input switched or projected) and at the
end.  Rows are in time order; at a jump two rows share a time.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from hybridc.diagnostics import Diagnostic
from hybridc.expr import format_number


@dataclass
class Event:
    time: float
    kind: str                    # jump, forbidden, input, projection, time-lock, zeno
    name: str
    source: str | None = None
    target: str | None = None
    safety: bool = False         # a jump into a safety location


@dataclass
class Piece:
    """Dense output of one stretch of flow in one location with constant inputs."""

    t0: float
    t1: float
    loc: int
    z0: np.ndarray
    flow: object = None           # exact: the location's AffineFlow (z(t) = e^{M (t - t0)} z0)
    sol: object = None            # else a solve_ivp OdeSolution for the states over [t0, t1]
    n: int = 0                    # number of states (the rest of z0 is constant)

    def at(self, t: float) -> np.ndarray:
        if self.flow is not None:
            return self.flow.dense(self.z0, t - self.t0)
        return np.concatenate([self.sol(t), self.z0[self.n:]])


@dataclass
class Trace:
    model: str
    states: list[str]
    inputs: list[str]
    clocks: set[str]
    location_names: list[str]
    safety: list[bool]
    times: np.ndarray
    Z: np.ndarray                  # rows of the augmented state (states, inputs, 1)
    loc: np.ndarray                # location index per row
    row_events: list[str]
    events: list[Event]
    grid: np.ndarray               # True for output-grid rows
    # the time derivative of each state per row (the flow of the row's location): an array, or a
    # function that computes it on first use (most runs never read it)
    derivatives_of: object
    status: str = "horizon"        # horizon, time-lock, zeno, forbidden
    horizon: float = 0.0
    diagnostics: list[Diagnostic] = field(default_factory=list)
    integrators: dict[str, str] = field(default_factory=dict)  # location -> integrator that ran there
    pieces: list[Piece] = field(default_factory=list)
    init: dict[str, float] = field(default_factory=dict)
    input_sources: dict[str, str] = field(default_factory=dict)

    # ---------------------------------------------------------------- access
    @cached_property
    def derivatives(self) -> np.ndarray:
        d = self.derivatives_of
        return d() if callable(d) else d

    @property
    def names(self) -> list[str]:
        return self.states + self.inputs

    @property
    def states_array(self) -> np.ndarray:
        return self.Z[:, :len(self.states)]

    @property
    def values(self) -> np.ndarray:
        return self.Z[:, :len(self.states) + len(self.inputs)]

    @property
    def end_time(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    @property
    def locations(self) -> list[str]:
        return [self.location_names[k] for k in self.loc]

    @property
    def jumps(self) -> list[Event]:
        return [e for e in self.events if e.kind == "jump"]

    def column(self, name: str) -> np.ndarray:
        if name in self.names:
            return self.Z[:, self.names.index(name)]
        if name.endswith("_dot") and name[:-4] in self.states:
            return self.derivatives[:, self.states.index(name[:-4])]
        raise KeyError(name)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.column(name)

    def at(self, t: float) -> np.ndarray:
        """Dense output: the values (states, inputs) at time t; at a jump, the state after it."""
        if not self.pieces:
            raise ValueError("this trace keeps no dense output")
        t = float(t)
        best = None
        for p in self.pieces:
            if p.t0 <= t <= p.t1:
                best = p
        if best is None:
            raise ValueError(f"t = {t} is outside the run [0, {self.end_time}]")
        return best.at(t)[:len(self.names)]

    def grid_rows(self) -> np.ndarray:
        return np.nonzero(self.grid)[0]

    # ---------------------------------------------------------------- CSV
    def csv_header(self) -> list[str]:
        dots = [f"{x}_dot" for x in self.states if x not in self.clocks]
        return ["time"] + self.names + dots + ["location", "event"]

    def to_csv(self) -> str:
        out = io.StringIO()
        out.write(",".join(self.csv_header()) + "\n")
        nv = len(self.names)
        dot_idx = [i for i, x in enumerate(self.states) if x not in self.clocks]
        for r in range(len(self.times)):
            cells = [_num(self.times[r])] + [_num(v) for v in self.Z[r, :nv]]
            cells += [_num(self.derivatives[r, i]) for i in dot_idx]
            cells += [_csv_text(self.location_names[self.loc[r]]), _csv_text(self.row_events[r])]
            out.write(",".join(cells) + "\n")
        return out.getvalue()

    def write_csv(self, path: str | Path) -> None:
        from hybridc.fileio import write_atomic

        write_atomic(path, self.to_csv())


def _num(v: float) -> str:
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    return format_number(v) if v == int(v) and abs(v) < 1e15 else repr(v)


def _csv_text(s: str) -> str:
    if any(ch in s for ch in ',"\n'):
        return '"' + s.replace('"', '""') + '"'
    return s
