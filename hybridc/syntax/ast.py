"""The .ha abstract syntax tree: frozen dataclasses mirroring the surface syntax.

Spans are excluded from equality (see hybridc.expr); comments are kept by the parser
beside the tree (Module.comments) so the formatter never loses one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hybridc.expr import Expr, Formula
from hybridc.source import Span


def _span_field():
    return field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Unit:
    """A product of base units with integer powers, as written: (("m", 1), ("s", -2))."""

    factors: tuple[tuple[str, int], ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Import:
    path: str
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Param:
    name: str
    unit: Unit | None
    value: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Assign:
    name: str
    value: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Scenario:
    name: str
    assigns: tuple[Assign, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class FlowEq:
    var: str
    rhs: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class FlowUse:
    """Application of a flow template: helly(C1, C2, alpha, beta)."""

    template: str
    args: tuple[Expr, ...]
    span: Span | None = _span_field()


FlowItem = FlowEq | FlowUse


@dataclass(frozen=True)
class Template:
    name: str
    params: tuple[str, ...]
    body: tuple[FlowItem, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Region:
    name: str
    formula: Formula
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Feature:
    name: str
    expr: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class BoxItem:
    feature: str
    lo: Expr
    hi: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Cell:
    name: str
    centroid: tuple[Expr, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Partition:
    name: str
    features: tuple[Feature, ...] | None  # None: the default (v_l - v_f, x_l - x_f, v_f)
    mean: tuple[Expr, ...] | None
    std: tuple[Expr, ...] | None
    box: tuple[BoxItem, ...]
    cells: tuple[Cell, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class VarDecl:
    kind: str  # "var" | "clock" | "input"
    name: str
    unit: Unit | None
    lo: Expr | None = None
    hi: Expr | None = None
    span: Span | None = _span_field()


@dataclass(frozen=True)
class LabelDecl:
    names: tuple[str, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Location:
    name: str
    markers: tuple[str, ...]
    flow: tuple[FlowItem, ...]
    invariant: Formula | None
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Reset:
    var: str
    value: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Transition:
    source: str
    target: str
    label: str | None
    guard: Formula | None
    resets: tuple[Reset, ...]
    span: Span | None = _span_field()
    source_span: Span | None = _span_field()
    target_span: Span | None = _span_field()


@dataclass(frozen=True)
class Doc:
    """A comment written by a generator: printed as `// text` lines where it stands.

    The parser never produces one (it keeps comments in Module.comments); lowering skips it."""

    text: str
    span: Span | None = _span_field()


AutItem = VarDecl | LabelDecl | Location | Transition | Doc


@dataclass(frozen=True)
class Automaton:
    name: str
    items: tuple[AutItem, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class System:
    name: str
    members: tuple[str, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class LocRef:
    automaton: str
    location: str
    span: Span | None = _span_field()


@dataclass(frozen=True)
class SetDecl:
    kind: str  # "initial" | "forbidden"
    at: tuple[LocRef, ...]
    formula: Formula | None
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Setting:
    key: str
    value: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Analysis:
    settings: tuple[Setting, ...]
    span: Span | None = _span_field()


Item = Import | Param | Scenario | Template | Region | Partition | Automaton | System | SetDecl | Analysis | Doc


@dataclass(frozen=True)
class Comment:
    text: str  # including the // or /* */
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Module:
    items: tuple[Item, ...]
    comments: tuple[Comment, ...] = field(default=(), compare=False)
    span: Span | None = _span_field()
