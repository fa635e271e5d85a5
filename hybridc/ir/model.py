"""IR parts: pydantic-validated, immutable values.

Invariants every part guarantees on construction (checked by pydantic validators);
invariants that relate parts to each other (names resolve, targets exist) are the
job of hybridc.ir.validate, run after lowering and after every pass.

Semantics fixed here, for every backend:
- Flows: `flow[x]` is the derivative of state variable x.  A state variable the flow
  does not mention keeps its value (x' = 0); a clock always has rate 1.
- Resets: `reset[x]` is x's value after the jump; unmentioned variables keep theirs.
- Predicates are conjunctions of constraints and Voronoi-cell memberships; the empty
  predicate is `true`.
- Guards are may-conditions; invariants force a jump (SpaceEx semantics).  A location
  marked urgent lets no time pass.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Literal

from pydantic import BaseModel, ConfigDict, field_validator, model_validator

from hybridc.expr import Expr, Num

RelOp = Literal["<=", "<", "==", ">=", ">"]


class _Part(BaseModel):
    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True, extra="forbid")


class VarKind(str, Enum):  # noqa: UP042 (str() of a member must stay 'Name.MEMBER', as before)
    STATE = "state"
    CLOCK = "clock"
    INPUT = "input"


class Variable(_Part):
    """A continuous variable owned by one automaton; inputs are bounded nondeterministic signals."""

    name: str
    kind: VarKind = VarKind.STATE
    unit: str | None = None
    lo: Expr | None = None  # documented range for states; the admissible range for inputs
    hi: Expr | None = None

    @field_validator("name")
    @classmethod
    def _identifier(cls, v: str) -> str:
        if not v.isidentifier():
            raise ValueError(f"not an identifier: {v!r}")
        return v

    @model_validator(mode="after")
    def _both_bounds(self) -> Variable:
        if (self.lo is None) != (self.hi is None):
            raise ValueError(f"{self.name}: give both bounds or none (the language writes `in [lo, hi]`)")
        return self


class Param(_Part):
    """A named constant; `value` may use other parameters."""

    name: str
    value: Expr
    unit: str | None = None


class Constraint(_Part):
    lhs: Expr
    op: RelOp
    rhs: Expr


FALSE = Constraint(lhs=Num(0.0), op="<=", rhs=Num(-1.0))


class CellRef(_Part):
    partition: str
    cell: str


class Predicate(_Part):
    """A conjunction; `true` when both tuples are empty."""

    constraints: tuple[Constraint, ...] = ()
    cells: tuple[CellRef, ...] = ()

    @property
    def is_true(self) -> bool:
        return not self.constraints and not self.cells

    def __and__(self, other: Predicate) -> Predicate:
        return Predicate(constraints=self.constraints + other.constraints, cells=self.cells + other.cells)


TRUE = Predicate()


class Location(_Part):
    name: str
    flow: dict[str, Expr] = {}
    invariant: Predicate = TRUE
    initial: bool = False
    safety: bool = False
    urgent: bool = False


class Transition(_Part):
    source: str
    target: str
    label: str | None = None
    guard: Predicate = TRUE
    reset: dict[str, Expr] = {}


class Partition(_Part):
    """A Voronoi partition of feature space, bounded by a box.

    Features are affine expressions of state variables (physical units); with `mean`
    and `std`, centroids live in standardised coordinates (z - mean) / std.
    """

    name: str
    features: tuple[tuple[str, Expr], ...]
    mean: tuple[float, ...] | None = None
    std: tuple[float, ...] | None = None
    box: tuple[tuple[float, float], ...]
    cells: tuple[tuple[str, tuple[float, ...]], ...]

    @model_validator(mode="after")
    def _shapes(self) -> Partition:
        n = len(self.features)
        if n == 0:
            raise ValueError("a partition needs at least one feature")
        for what, vec in (("mean", self.mean), ("std", self.std)):
            if vec is not None and len(vec) != n:
                raise ValueError(f"{what} has {len(vec)} entries but there are {n} features")
        if self.std is not None and any(not (s > 0 and math.isfinite(s)) for s in self.std):
            raise ValueError("every std entry must be a positive finite number")
        if len(self.box) != n:
            raise ValueError(f"the box bounds {len(self.box)} features but there are {n}")
        for lo, hi in self.box:
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"box interval [{lo}, {hi}] is empty or not finite")
        if not self.cells:
            raise ValueError("a partition needs at least one cell")
        for name, c in self.cells:
            if len(c) != n:
                raise ValueError(f"cell {name} has {len(c)} coordinates but there are {n} features")
            if not all(math.isfinite(x) for x in c):
                raise ValueError(f"cell {name} has a coordinate that is not finite")
        return self

    def cell_names(self) -> list[str]:
        return [name for name, _ in self.cells]


class StateSet(_Part):
    """Locations (automaton -> location; an automaton left out is unconstrained) and a predicate."""

    locations: dict[str, str] = {}
    predicate: Predicate = TRUE


class Analysis(_Part):
    horizon: float | None = None
    step: float | None = None
    directions: str | None = None
    iter_max: int | None = None
    max_jumps: int | None = None
    rel_err: float | None = None
    abs_err: float | None = None

    @model_validator(mode="after")
    def _positive(self) -> Analysis:
        for key in ("horizon", "step", "rel_err", "abs_err"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key} must be a positive number, not {v}")
        if self.directions is not None and not (
            self.directions in ("box", "oct") or (self.directions.startswith("uni") and self.directions[3:].isdigit())
        ):
            raise ValueError(f"directions must be box, oct or uniN, not {self.directions!r}")
        return self


ANALYSIS_KEYS = tuple(Analysis.model_fields)
