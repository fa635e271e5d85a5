"""AST -> IR: resolve names, expand templates and regions, check kinds and units.

Lowering reports every error it can find (HC1xx, each with a span) before giving
up, and produces a Network that satisfies hybridc.ir.validate.  A scenario and
--set overrides are applied here, to the parameter table, so that every later
stage sees one consistent set of values.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from itertools import product

from pydantic import ValidationError

from hybridc import diagnostics as D
from hybridc import expr as E
from hybridc.ir.model import (
    ANALYSIS_KEYS,
    FALSE,
    TRUE,
    Analysis,
    CellRef,
    Constraint,
    Location,
    Param,
    Partition,
    Predicate,
    StateSet,
    Transition,
    Variable,
    VarKind,
)
from hybridc.ir.network import Automaton, Network, ParamCycle, evaluate_params
from hybridc.source import Span
from hybridc.syntax import ast as A
from hybridc.units import DIMENSIONLESS, SECOND, Unit, format_unit

DEFAULT_FEATURES = (("dv", "v_l - v_f"), ("dx", "x_l - x_f"), ("vf", "v_f"))
_FLIP = {"<=": ">", "<": ">=", ">=": "<", ">": "<="}
_TEMPLATE_DEPTH = 16


@dataclass
class _Ctx:
    diags: list[D.Diagnostic] = field(default_factory=list)

    def err(self, code: D.Code, message: str, span: Span | None, hint: str | None = None) -> None:
        self.diags.append(D.Diagnostic(code, message, span, hint))


def _suggest(name: str, candidates) -> str | None:
    close = difflib.get_close_matches(name, list(candidates), n=1)
    return f"did you mean '{close[0]}'?" if close else None


class Lowerer:
    def __init__(self, items: list[A.Item], name: str, scenario: str | None, sets: dict[str, float] | None):
        self.items = items
        self.name = name
        self.scenario = scenario
        self.sets = dict(sets or {})
        self.ctx = _Ctx()
        self.net = Network(name)
        self.smap = self.net.source_map
        self.templates: dict[str, A.Template] = {}
        self.regions: dict[str, A.Region] = {}
        self.region_cache: dict[str, list[Predicate] | None] = {}
        self.expanding: set[str] = set()
        self._values_cache: set[str] | None = None
        self.param_units: dict[str, Unit | None] = {}
        self.var_units: dict[str, Unit | None] = {}
        self.values: dict[str, float] = {}
        self.decl_spans: dict[str, Span | None] = {}

    # ------------------------------------------------------------------ driver
    def run(self) -> Network:
        items = self.items
        by_kind: dict[type, list] = {}
        for it in items:
            by_kind.setdefault(type(it), []).append(it)
        self._declare_globals(items)
        self._params(by_kind.get(A.Param, []), by_kind.get(A.Scenario, []))
        for aut in by_kind.get(A.Automaton, []):
            self._declare_variables(aut)
        for part in by_kind.get(A.Partition, []):
            self._partition(part)
        automata = {a.name: a for a in by_kind.get(A.Automaton, [])}
        for aut in automata.values():
            self._automaton(aut)
        self._system(by_kind.get(A.System, []), automata)
        self._sets(by_kind.get(A.SetDecl, []))
        self._analysis(by_kind.get(A.Analysis, []))
        if D.has_errors(self.ctx.diags):
            raise D.DiagnosticError(self.ctx.diags)
        return self.net

    # ------------------------------------------------------------------ names
    def _declare_globals(self, items) -> None:
        seen: dict[str, tuple[str, Span | None]] = {}

        def declare(name: str, what: str, span: Span | None) -> None:
            if name in RESERVED:
                self.ctx.err(D.DUPLICATE, f"'{name}' is a reserved word and cannot name a {what}", span,
                             f"choose another name, e.g. {name}_")
            elif name in seen:
                prev_what, prev_span = seen[name]
                self.ctx.diags.append(D.Diagnostic(
                    D.DUPLICATE, f"'{name}' is already declared as a {prev_what}", span,
                    "rename one of them", (D.Note("first declared here", prev_span),)))
            else:
                seen[name] = (what, span)
                self.decl_spans[name] = span

        for it in items:
            match it:
                case A.Param() | A.Template() | A.Region() | A.Partition() | A.Automaton():
                    declare(it.name, type(it).__name__.lower(), it.span)
            if isinstance(it, A.Template):
                self.templates[it.name] = it
            elif isinstance(it, A.Region):
                self.regions[it.name] = it
            elif isinstance(it, A.Automaton):
                for sub in it.items:
                    if isinstance(sub, A.VarDecl):
                        declare(sub.name, {"var": "variable", "clock": "clock", "input": "input"}[sub.kind], sub.span)
        scen: dict[str, Span | None] = {}
        for it in items:
            if isinstance(it, A.Scenario):
                if it.name in scen:
                    self.ctx.err(D.DUPLICATE, f"scenario '{it.name}' is defined twice", it.span)
                scen[it.name] = it.span

    # ------------------------------------------------------------------ params
    def _params(self, params: list[A.Param], scenarios: list[A.Scenario]) -> None:
        table: dict[str, Param] = {}
        for p in params:
            before = len(self.ctx.diags)
            self._check_kinds(p.value)
            if len(self.ctx.diags) > before:
                continue
            bad = [n for n in E.names(p.value) if n not in {q.name for q in params}]
            for n in bad:
                self._unknown_in_param(n, p)
            unit = _unit(p.unit)
            self.param_units[p.name] = unit
            table[p.name] = Param(name=p.name, value=p.value, unit=format_unit(unit) if unit else None)
            self.smap.add(("param", p.name), p.span)
        if D.has_errors(self.ctx.diags):
            self.net.params = table  # keep later stages from reporting every use as unknown
            return
        for p in params:
            declared = self.param_units[p.name]
            actual = self._safe_unit(p.value)
            if declared is not None and actual is not None and declared != actual:
                self.ctx.err(D.UNIT_MISMATCH, f"parameter '{p.name}' is declared in {declared}, "
                             f"but its value is in {actual}", p.value.span or p.span)
        for s in scenarios:
            assigns: dict[str, E.Expr] = {}
            for a in s.assigns:
                if a.name not in table:
                    self.ctx.err(D.UNKNOWN_NAME, f"scenario '{s.name}' sets '{a.name}', which is not a parameter",
                                 a.span, _suggest(a.name, table))
                    continue
                if not self._check_kinds(a.value):
                    continue
                assigns[a.name] = a.value
                self.smap.add(("scenario", s.name, a.name), a.span)
            self.net.scenarios[s.name] = assigns
            self._evaluate({**table, **{k: table[k].model_copy(update={"value": v}) for k, v in assigns.items()}},
                           f" in scenario '{s.name}'")
        active = dict(table)
        if self.scenario is not None:
            if self.scenario not in self.net.scenarios:
                self.ctx.err(D.UNKNOWN_SCENARIO, f"there is no scenario '{self.scenario}'", None,
                             _suggest(self.scenario, self.net.scenarios) or
                             f"scenarios in this model: {', '.join(self.net.scenarios) or 'none'}")
            else:
                for k, v in self.net.scenarios[self.scenario].items():
                    active[k] = active[k].model_copy(update={"value": v})
        for k, v in self.sets.items():
            if k not in active:
                self.ctx.err(D.BAD_OVERRIDE, f"--set {k}=...: '{k}' is not a parameter of this model", None,
                             _suggest(k, active))
                continue
            if not math.isfinite(v):
                self.ctx.err(D.BAD_OVERRIDE, f"--set {k}={v}: the value must be a finite number", None)
                continue
            active[k] = active[k].model_copy(update={"value": E.Num(float(v))})
        self.net.params = active
        self.values = self._evaluate(active, "") or {}

    def _check_kinds(self, e) -> bool:
        """Conditions where a number is expected (names are checked separately); True if there are none."""
        for node in _walk(e):
            if isinstance(node, (E.Chain, E.And, E.Or, E.Not, E.InCell, E.BoolConst)):
                self.ctx.err(D.WRONG_KIND, "a condition is used where a number is expected", node.span or e.span)
                return False
        return True

    def _unknown_in_param(self, n: str, p: A.Param) -> None:
        span = next((x.span for x in _walk(p.value) if isinstance(x, E.Name) and x.id == n), p.span)
        kind = "a variable" if self._declared_var(n) else "not declared"
        code = D.WRONG_KIND if self._declared_var(n) else D.UNKNOWN_NAME
        self.ctx.err(code, f"parameter '{p.name}' uses '{n}', which is {kind}", span,
                     "parameters may only use numbers and other parameters" if code is D.WRONG_KIND
                     else _suggest(n, self.decl_spans))

    def _declared_var(self, n: str) -> bool:
        return any(isinstance(it, A.Automaton) and any(isinstance(s, A.VarDecl) and s.name == n for s in it.items)
                   for it in self.items)

    def _evaluate(self, table: dict[str, Param], where: str) -> dict[str, float] | None:
        try:
            return evaluate_params(table)
        except ParamCycle as exc:
            self.ctx.err(D.BAD_PARAMETER, f"parameter '{exc.name}' depends on itself{where}",
                         self.smap.get("param", exc.name))
        except E.EvalError as exc:
            name = getattr(exc, "param", "?")
            span = exc.node.span or self.smap.get("param", name)
            self.ctx.err(D.BAD_PARAMETER, f"parameter '{name}'{where}: {exc}", span,
                         "give the parameter a finite value")
        return None

    # ------------------------------------------------------------------ variables
    def _declare_variables(self, aut: A.Automaton) -> None:
        a = Automaton(aut.name)
        labels: list[str] = []
        for it in aut.items:
            if isinstance(it, A.VarDecl):
                kind = {"var": VarKind.STATE, "clock": VarKind.CLOCK, "input": VarKind.INPUT}[it.kind]
                unit = _unit(it.unit)
                if kind is VarKind.CLOCK and unit is None:
                    unit = SECOND
                if kind is VarKind.CLOCK and unit != SECOND:
                    self.ctx.err(D.UNIT_MISMATCH, f"clock '{it.name}' must be in seconds, not {unit}", it.span)
                self.var_units[it.name] = unit
                lo, hi = it.lo, it.hi
                if not all([self._check_const(b, f"the bounds of '{it.name}'") for b in (lo, hi) if b is not None]):
                    lo = hi = None  # reported
                a.variables[it.name] = Variable(name=it.name, kind=kind, unit=format_unit(unit) if unit else None,
                                                lo=lo, hi=hi)
                self.smap.add(("var", it.name), it.span)
            elif isinstance(it, A.LabelDecl):
                for n in it.names:
                    if n in labels:
                        self.ctx.err(D.DUPLICATE, f"label '{n}' is declared twice in '{aut.name}'", it.span)
                    labels.append(n)
                    self.smap.add(("label", aut.name, n), it.span)
        a.labels = tuple(labels)
        self.net.automata[aut.name] = a
        self.smap.add(("automaton", aut.name), aut.span)

    def _check_const(self, e: E.Expr, what: str) -> bool:
        """Report what keeps e from being a constant; True if it is one."""
        if not self._check_kinds(e):
            return False
        before = len(self.ctx.diags)
        for node in _walk(e):
            if isinstance(node, E.Name) and node.id not in self.net.params:
                code = D.WRONG_KIND if self._declared_var(node.id) else D.UNKNOWN_NAME
                self.ctx.err(code, f"{what} must be constant, but '{node.id}' is not a parameter", node.span,
                             _suggest(node.id, self.net.params))
        return len(self.ctx.diags) == before

    # ------------------------------------------------------------------ partitions
    def _partition(self, p: A.Partition) -> None:
        if p.features is None:
            from hybridc.syntax.parse import parse_text  # default features, written as text once

            feats = []
            for fname, text in DEFAULT_FEATURES:
                m = parse_text(f"param __f = {text}", "<default features>")
                feats.append((fname, m.items[0].value))
            missing = sorted({n for _, e in feats for n in E.names(e) if not self.net.is_var(n)})
            if missing:
                self.ctx.err(D.BAD_PARTITION, f"partition '{p.name}' has no `features` line, and the default "
                             f"features use {', '.join(missing)}, which are not variables", p.span,
                             "declare them: features dv = v_l - v_f, dx = x_l - x_f, vf = v_f")
                return
        else:
            feats = [(f.name, f.expr) for f in p.features]
        if not all([self._check_expr(fexpr, allow_vars=True) for _, fexpr in feats]):
            return  # reported; a Partition built from it would only add pydantic's words
        names = [f for f, _ in feats]
        box: dict[str, tuple[float, float]] = {}
        for b in p.box:
            if b.feature not in names:
                self.ctx.err(D.BAD_PARTITION, f"box bounds '{b.feature}', which is not a feature of '{p.name}'",
                             b.span, f"features: {', '.join(names)}")
                continue
            box[b.feature] = (self._const(b.lo), self._const(b.hi))
        missing = [n for n in names if n not in box]
        if missing:
            self.ctx.err(D.BAD_PARTITION, f"the box of partition '{p.name}' does not bound {', '.join(missing)}",
                         p.span, "every feature needs an interval: box " +
                         ", ".join(f"{n} in [lo, hi]" for n in missing))
            return
        cells = []
        seen: set[str] = set()
        for c in p.cells:
            if c.name in seen:
                self.ctx.err(D.DUPLICATE, f"cell '{c.name}' is defined twice in '{p.name}'", c.span)
            seen.add(c.name)
            cells.append((c.name, tuple(self._const(x) for x in c.centroid)))
            self.smap.add(("partition", p.name, "cell", c.name), c.span)
        mean = tuple(self._const(x) for x in p.mean) if p.mean is not None else None
        std = tuple(self._const(x) for x in p.std) if p.std is not None else None
        numbers = [x for lo_hi in box.values() for x in lo_hi] + [x for _, c in cells for x in c]
        if None in numbers + list(mean or ()) + list(std or ()):
            return  # reported already
        try:
            part = Partition(
                name=p.name, features=tuple(feats), box=tuple(box[n] for n in names), cells=tuple(cells),
                mean=mean, std=std)
        except ValidationError as exc:
            self.ctx.err(D.BAD_PARTITION, f"partition '{p.name}': {_first_error(exc)}", p.span)
            return
        self.net.partitions[p.name] = part
        self.smap.add(("partition", p.name), p.span)

    def _const(self, e: E.Expr) -> float | None:
        """The value of a constant expression; None after reporting why there is none."""
        if not self._check_const(e, "this value"):
            return None
        try:
            return E.evaluate(e, self.values)
        except E.EvalError as exc:
            self.ctx.err(D.BAD_PARAMETER, str(exc), exc.node.span or e.span)
            return None

    # ------------------------------------------------------------------ automata
    def _automaton(self, aut: A.Automaton) -> None:
        a = self.net.automata[aut.name]
        for it in aut.items:
            if isinstance(it, A.Location):
                if it.name in a.graph:
                    self.ctx.diags.append(D.Diagnostic(
                        D.DUPLICATE, f"location '{it.name}' is defined twice in '{aut.name}'", it.span,
                        "rename one of them",
                        (D.Note("first defined here", self.smap.get("location", aut.name, it.name)),)))
                    continue
                a.add_location(self._location(a, it))
        for it in aut.items:
            if isinstance(it, A.Transition):
                tr = self._transition(a, it)
                if tr is not None:
                    tid = a.add_transition(tr)
                    self.smap.add(("transition", aut.name, tid), it.span)
                    self.smap.add(("transition", aut.name, tid, "guard"), it.guard.span if it.guard else None)
                    for r in it.resets:
                        self.smap.add(("transition", aut.name, tid, "reset", r.var), r.span)
        if len(a.graph) == 0:
            self.ctx.err(D.NO_INITIAL, f"automaton '{aut.name}' has no locations", aut.span)

    def _location(self, a: Automaton, loc: A.Location) -> Location:
        path = ("location", a.name, loc.name)
        self.smap.add(path, loc.span)
        flow: dict[str, E.Expr] = {}
        for name, rhs, span in self._expand_flow(loc.flow, 0):
            if self._assignable(a, name, span, "flow", VarKind.STATE):
                if name in flow:
                    self.ctx.err(D.FLOW_CONFLICT, f"the derivative of '{name}' is defined twice in '{loc.name}'", span)
                    continue
                if not self._check_expr(rhs, allow_vars=True):
                    continue
                self._check_units_eq(self.var_units.get(name), rhs, span, f"{name}'", per_second=True)
                flow[name] = rhs
                self.smap.add(path + ("flow", name), span)
        invariant = TRUE
        if loc.invariant is not None:
            invariant = self._convex(loc.invariant, f"the invariant of '{loc.name}'")
            self.smap.add(path + ("invariant",), loc.invariant.span)
        markers = set(loc.markers)
        for m in loc.markers:
            if loc.markers.count(m) > 1:
                self.ctx.err(D.DUPLICATE, f"marker '{m}' is given twice", loc.span)
                break
        return Location(name=loc.name, flow=flow, invariant=invariant, initial="initial" in markers,
                        safety="safety" in markers, urgent="urgent" in markers)

    def _expand_flow(self, items, depth: int):
        for item in items:
            if isinstance(item, A.FlowEq):
                yield item.var, item.rhs, item.span
                continue
            t = self.templates.get(item.template)
            if t is None:
                self.ctx.err(D.UNKNOWN_NAME, f"there is no flow template '{item.template}'", item.span,
                             _suggest(item.template, self.templates))
                continue
            if len(t.params) != len(item.args):
                self.ctx.err(D.ARITY, f"template '{t.name}' takes {len(t.params)} arguments "
                             f"({', '.join(t.params)}), not {len(item.args)}", item.span)
                continue
            if depth >= _TEMPLATE_DEPTH:
                self.ctx.err(D.ARITY, f"templates are nested more than {_TEMPLATE_DEPTH} deep (a cycle?)", item.span)
                continue
            mapping = dict(zip(t.params, item.args))
            body = [A.FlowEq(f.var, E.substitute(f.rhs, mapping), item.span) if isinstance(f, A.FlowEq)
                    else A.FlowUse(f.template, tuple(E.substitute(x, mapping) for x in f.args), item.span)
                    for f in t.body]
            yield from self._expand_flow(body, depth + 1)

    def _assignable(self, a: Automaton, name: str, span, what: str, *kinds: VarKind) -> bool:
        var = a.variables.get(name)
        if var is not None and var.kind in kinds:
            return True
        if var is not None:
            why = {VarKind.INPUT: "an input (inputs are chosen by the environment)",
                   VarKind.CLOCK: "a clock (clocks always advance at rate 1)"}.get(var.kind, var.kind.value)
            self.ctx.err(D.BAD_TARGET, f"the {what} cannot set '{name}': it is {why}", span)
            return False
        owner = self.net.owner(name)
        if owner is not None:
            self.ctx.err(D.BAD_TARGET, f"the {what} of '{a.name}' cannot set '{name}', which belongs to '{owner}'",
                         span, f"move this to automaton '{owner}' or synchronise through a label")
        else:
            self.ctx.err(D.UNKNOWN_NAME, f"'{name}' is not a variable of '{a.name}'", span,
                         _suggest(name, a.variables) or f"declare it: var {name}")
        return False

    def _transition(self, a: Automaton, t: A.Transition) -> Transition | None:
        ok = True
        for end, span in ((t.source, t.source_span), (t.target, t.target_span)):
            if end not in a.graph:
                self.ctx.err(D.UNKNOWN_LOCATION, f"'{a.name}' has no location '{end}'", span,
                             _suggest(end, a.graph.nodes))
                ok = False
        if t.label is not None and t.label not in a.labels:
            self.ctx.err(D.UNKNOWN_NAME, f"label '{t.label}' is not declared in '{a.name}'", t.span,
                         f"declare it in the automaton: label {t.label}")
            ok = False
        guard = TRUE if t.guard is None else self._convex(t.guard, "a guard")
        reset: dict[str, E.Expr] = {}
        for r in t.resets:
            if self._assignable(a, r.var, r.span, "reset", VarKind.STATE, VarKind.CLOCK):
                if r.var in reset:
                    self.ctx.err(D.FLOW_CONFLICT, f"'{r.var}' is reset twice on one transition", r.span)
                    continue
                if not self._check_expr(r.value, allow_vars=True):
                    continue
                self._check_units_eq(self.var_units.get(r.var), r.value, r.span, r.var)
                reset[r.var] = r.value
        if not ok:
            return None
        return Transition(source=t.source, target=t.target, label=t.label, guard=guard, reset=reset)

    # ------------------------------------------------------------------ formulas
    def _convex(self, f: E.Formula, what: str) -> Predicate:
        dnf = self._dnf(f)
        if dnf is None:
            return TRUE
        if len(dnf) != 1:
            self.ctx.err(D.NOT_CONVEX, f"{what} must be one convex set (a conjunction), "
                         "but this is a union of several", f.span,
                         "split a disjunctive guard into several transitions; an invariant must be convex")
            return TRUE
        return dnf[0]

    def _dnf(self, f: E.Formula, negate: bool = False) -> list[Predicate] | None:
        """Disjunctive normal form; None after reporting an error."""
        match f:
            case E.BoolConst(value=v):
                return [TRUE] if v != negate else [Predicate(constraints=(FALSE,))]
            case E.Chain(operands=ops, ops=rels):
                atoms = []
                for lhs, op, rhs in zip(ops, rels, ops[1:]):
                    for side in (lhs, rhs):
                        self._check_expr(side, allow_vars=True)
                    self._check_units_same(lhs, rhs, f.span)
                    if op == "!=":
                        if not negate:
                            return [Predicate(constraints=(Constraint(lhs=lhs, op="<", rhs=rhs),)),
                                    Predicate(constraints=(Constraint(lhs=lhs, op=">", rhs=rhs),))]
                        op = "=="
                    atoms.append((lhs, op, rhs))
                if not negate:
                    return [Predicate(constraints=tuple(Constraint(lhs=lhs, op=op, rhs=rhs) for lhs, op, rhs in atoms))]
                out = []
                for lhs, op, rhs in atoms:
                    if op == "==":
                        out += [Predicate(constraints=(Constraint(lhs=lhs, op="<", rhs=rhs),)),
                                Predicate(constraints=(Constraint(lhs=lhs, op=">", rhs=rhs),))]
                    else:
                        out.append(Predicate(constraints=(Constraint(lhs=lhs, op=_FLIP[op], rhs=rhs),)))
                return out
            case E.And(items=items) | E.Or(items=items):
                parts = [self._dnf(i, negate) for i in items]
                if any(p is None for p in parts):
                    return None
                conj = isinstance(f, E.And) != negate
                if not conj:
                    return [q for p in parts for q in p]
                if math.prod(len(p) for p in parts) > 4096:
                    self.ctx.err(D.NOT_CONVEX, "this formula expands into more than 4096 convex pieces", f.span)
                    return None
                out = []
                for combo in product(*parts):
                    acc = TRUE
                    for q in combo:
                        acc = acc & q
                    out.append(acc)
                return out
            case E.Not(item=i):
                return self._dnf(i, not negate)
            case E.InCell(partition=p, cell=c):
                part = self.net.partitions.get(p)
                if part is None:
                    self.ctx.err(D.UNKNOWN_NAME, f"there is no partition '{p}'", f.span,
                                 _suggest(p, self.net.partitions))
                    return None
                if c not in part.cell_names():
                    self.ctx.err(D.UNKNOWN_NAME, f"partition '{p}' has no cell '{c}'", f.span,
                                 _suggest(c, part.cell_names()))
                    return None
                if negate:
                    self.ctx.err(D.NOT_CONVEX, f"'not in {p}.{c}' is not convex", f.span,
                                 "name the neighbouring cells instead")
                    return None
                return [Predicate(cells=(CellRef(partition=p, cell=c),))]
            case E.Name(id=n) if n in self.regions:
                return self._region(n, negate, f.span)
            case E.Name(id=n):
                if self.net.is_var(n) or n in self.net.params:
                    self.ctx.err(D.WRONG_KIND, f"'{n}' is a number, but a condition is expected here", f.span,
                                 f"compare it: {n} >= 0")
                else:
                    self.ctx.err(D.UNKNOWN_NAME, f"there is no region '{n}'", f.span, _suggest(n, self.regions))
                return None
        self.ctx.err(D.WRONG_KIND, "a number is used where a condition is expected", getattr(f, "span", None),
                     "write a comparison such as x <= 3")
        return None

    def _region(self, name: str, negate: bool, span) -> list[Predicate] | None:
        if name in self.expanding:
            self.ctx.err(D.WRONG_KIND, f"region '{name}' is defined through itself", span,
                         "a region may use other regions, but not in a cycle")
            return None
        if name not in self.region_cache:
            self.expanding.add(name)
            self.region_cache[name] = self._dnf(self.regions[name].formula)
            self.expanding.discard(name)
        dnf = self.region_cache[name]
        if dnf is None:
            return None
        if not negate:
            return dnf
        r = self.regions[name]
        return self._dnf(E.Not(r.formula, span=span))

    # ------------------------------------------------------------------ expressions
    def _check_expr(self, e, allow_vars: bool) -> bool:
        """Report unknown names and functions and conditions inside e; True if there are none."""
        known = self._value_names() if allow_vars else self.net.params
        before = len(self.ctx.diags)
        for node in _walk(e):
            t = type(node)
            if t is E.Name:
                n = node.id
                if n in known:
                    continue
                if n in self.regions:
                    self.ctx.err(D.WRONG_KIND, f"'{n}' is a region, but a number is expected here", node.span)
                else:
                    self.ctx.err(D.UNKNOWN_NAME, f"unknown name '{n}'", node.span,
                                 _suggest(n, list(self.net.params) + list(self.net.variables)))
            elif t is E.Call:
                fn = node.fn
                if fn not in E.FUNCTIONS:
                    self.ctx.err(D.UNKNOWN_NAME, f"unknown function '{fn}'", node.span,
                                 _suggest(fn, E.FUNCTIONS) or f"functions: {', '.join(E.FUNCTIONS)}")
                elif len(node.args) != E.FUNCTION_ARITY.get(fn, 1):
                    self.ctx.err(D.ARITY, f"'{fn}' takes {E.FUNCTION_ARITY.get(fn, 1)} argument(s)", node.span)
            elif t in _FORMULA_NODES:
                self.ctx.err(D.WRONG_KIND, "a condition is used where a number is expected", node.span or e.span)
        return len(self.ctx.diags) == before

    def _value_names(self) -> set[str]:
        """Parameters and every declared variable (fixed once the automata are declared)."""
        if self._values_cache is None:
            self._values_cache = set(self.net.params) | set(self.net.variables)
        return self._values_cache

    # units: None = unknown (polymorphic); a mismatch is reported once per site
    def _unit_of(self, e) -> Unit | None:
        match e:
            case E.Num():
                return None
            case E.Name(id=n):
                return self.var_units.get(n) if n in self.var_units else self.param_units.get(n)
            case E.Neg(arg=a):
                return self._unit_of(a)
            case E.Bin(op="+" | "-", left=a, right=b):
                ua, ub = self._unit_of(a), self._unit_of(b)
                if ua is not None and ub is not None and ua != ub:
                    raise _UnitClash(ua, ub, e)
                return ua if ua is not None else ub
            case E.Bin(op="*", left=a, right=b):
                ua, ub = self._unit_of(a), self._unit_of(b)
                return None if ua is None or ub is None else ua * ub
            case E.Bin(op="/", left=a, right=b):
                ua, ub = self._unit_of(a), self._unit_of(b)
                if ua is None or ub is None:
                    return None
                return ua / ub
            case E.Bin(op="^", left=a, right=b):
                ua = self._unit_of(a)
                if ua is None or ua == DIMENSIONLESS:
                    return ua
                if isinstance(b, E.Num) and b.value == int(b.value):
                    return ua ** int(b.value)
                return None
        return None

    def _safe_unit(self, e) -> Unit | None:
        try:
            return self._unit_of(e)
        except _UnitClash as clash:
            self.ctx.err(D.UNIT_MISMATCH, f"adding {clash.a} to {clash.b}", clash.node.span or e.span,
                         "check the units of both terms")
            return None

    def _check_units_same(self, lhs, rhs, span) -> None:
        ua, ub = self._safe_unit(lhs), self._safe_unit(rhs)
        if ua is not None and ub is not None and ua != ub:
            self.ctx.err(D.UNIT_MISMATCH, f"comparing {ua} with {ub}", span, "both sides need the same unit")

    def _check_units_eq(self, target: Unit | None, rhs, span, what: str, per_second: bool = False) -> None:
        ur = self._safe_unit(rhs)
        if target is None or ur is None:
            return
        want = target / SECOND if per_second else target
        if want != ur:
            self.ctx.err(D.UNIT_MISMATCH, f"{what} is in {want}, but the right-hand side is in {ur}", span)

    # ------------------------------------------------------------------ system and sets
    def _system(self, systems: list[A.System], automata: dict[str, A.Automaton]) -> None:
        if len(systems) > 1:
            self.ctx.err(D.NO_SYSTEM, "the model declares more than one system", systems[1].span,
                         "keep one `system` line")
            return
        if not systems:
            self.net.name = self.name
            return
        s = systems[0]
        self.net.name = s.name
        order = {}
        for m in s.members:
            if m not in automata:
                self.ctx.err(D.UNKNOWN_NAME, f"system '{s.name}' composes '{m}', which is not an automaton",
                             s.span, _suggest(m, automata))
            elif m in order:
                self.ctx.err(D.DUPLICATE, f"'{m}' appears twice in system '{s.name}'", s.span)
            else:
                order[m] = self.net.automata[m]
        self.net.automata = order
        self.smap.add(("system",), s.span)

    def _sets(self, decls: list[A.SetDecl]) -> None:
        initial, forbidden = [], []
        for d in decls:
            locs: dict[str, str] = {}
            for ref in d.at:
                a = self.net.automata.get(ref.automaton)
                if a is None:
                    self.ctx.err(D.UNKNOWN_NAME, f"there is no automaton '{ref.automaton}' in the system", ref.span,
                                 _suggest(ref.automaton, self.net.automata))
                elif ref.location not in a.graph:
                    self.ctx.err(D.UNKNOWN_LOCATION, f"'{ref.automaton}' has no location '{ref.location}'",
                                 ref.span, _suggest(ref.location, a.graph.nodes))
                elif ref.automaton in locs:
                    self.ctx.err(D.DUPLICATE, f"two locations of '{ref.automaton}' in one set", ref.span,
                                 "write two separate set declarations")
                else:
                    locs[ref.automaton] = ref.location
            dnf = [TRUE] if d.formula is None else self._dnf(d.formula)
            if dnf is None:
                continue
            target = initial if d.kind == "initial" else forbidden
            for pred in dnf:
                idx = len(target)
                target.append(StateSet(locations=locs, predicate=pred))
                self.smap.add((d.kind, idx), d.span)
        self.net.initial, self.net.forbidden = tuple(initial), tuple(forbidden)
        if not initial:
            for a in self.net.automata.values():
                if len(a.graph) and not a.initial_locations:
                    self.ctx.err(D.NO_INITIAL, f"automaton '{a.name}' has no initial location",
                                 self.smap.get("automaton", a.name), "mark one: location NAME initial { ... }")
        for a in self.net.automata.values():
            if len(a.graph) and not a.initial_locations and not any(a.name in s.locations for s in initial):
                if initial:
                    self.ctx.err(D.NO_INITIAL, f"automaton '{a.name}' has no initial location",
                                 self.smap.get("automaton", a.name),
                                 f"mark one `initial`, or name it: initial at {a.name}.LOCATION: ...")

    def _analysis(self, blocks: list[A.Analysis]) -> None:
        values: dict = {}
        for b in blocks:
            for s in b.settings:
                if s.key not in ANALYSIS_KEYS:
                    self.ctx.err(D.BAD_SETTING, f"unknown analysis setting '{s.key}'", s.span,
                                 _suggest(s.key, ANALYSIS_KEYS) or f"settings: {', '.join(ANALYSIS_KEYS)}")
                    continue
                if s.key in values:
                    self.ctx.err(D.DUPLICATE, f"analysis setting '{s.key}' is given twice", s.span)
                if s.key == "directions":
                    if not isinstance(s.value, E.Name):
                        self.ctx.err(D.BAD_SETTING, "directions must be box, oct or uniN", s.span)
                        continue
                    values[s.key] = s.value.id
                else:
                    v = self._const(s.value)
                    if v is None:
                        continue  # reported
                    if s.key in ("iter_max", "max_jumps") and not math.isfinite(v):
                        self.ctx.err(D.BAD_SETTING, f"{s.key} must be a whole number, not {v}", s.span)
                        continue
                    values[s.key] = int(v) if s.key in ("iter_max", "max_jumps") else v
                self.smap.add(("analysis", s.key), s.span)
        try:
            self.net.analysis = Analysis(**values)
        except ValidationError as exc:
            span = blocks[0].span if blocks else None
            self.ctx.err(D.BAD_SETTING, _first_error(exc), span)


RESERVED = frozenset("""import param scenario template region partition automaton system initial forbidden
analysis var clock input label location transition on when do flow invariant features mean std box cell in not
true false at safety urgent""".split())


def _article(what: str) -> str:
    return ("an " if what[0] in "aeiou" else "a ") + what


_FORMULA_NODES = (E.Chain, E.And, E.Or, E.Not, E.InCell, E.BoolConst)


class _UnitClash(Exception):
    def __init__(self, a: Unit, b: Unit, node):
        self.a, self.b, self.node = a, b, node


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    msg = err.get("msg", str(exc))
    return msg.removeprefix("Value error, ")


def _unit(u: A.Unit | None) -> Unit | None:
    return None if u is None else Unit.of(u.factors)


def _walk(e):
    """Every node of an expression or formula tree, depth first."""
    stack = [e]
    while stack:
        n = stack.pop()
        if n is None:
            continue
        yield n
        match n:
            case E.Neg(arg=a):
                stack.append(a)
            case E.Bin(left=a, right=b):
                stack += [b, a]
            case E.Call(args=args):
                stack += reversed(args)
            case E.Chain(operands=ops):
                stack += reversed(ops)
            case E.And(items=items) | E.Or(items=items):
                stack += reversed(items)
            case E.Not(item=i):
                stack.append(i)


def lower(items: list[A.Item], name: str = "model", scenario: str | None = None,
          sets: dict[str, float] | None = None) -> Network:
    """Lower the items of a model (imports already spliced in); raises DiagnosticError."""
    return Lowerer(items, name, scenario, sets).run()
