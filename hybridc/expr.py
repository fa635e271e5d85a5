"""Expressions and formulas: one small immutable tree shared by the AST and the IR.

Spans are carried on nodes but excluded from equality and hashing, so two trees are
equal exactly when they mean the same text (positions never matter).  Formulas
(relations, connectives, cell membership) only occur in the AST; the IR keeps
linear constraints instead (see hybridc.ir.model).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from hybridc.source import Span


def _span_field():
    return field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Num:
    value: float
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Name:
    id: str
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Neg:
    arg: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Bin:
    op: str  # one of + - * / ^
    left: Expr
    right: Expr
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Call:
    fn: str
    args: tuple[Expr, ...]
    span: Span | None = _span_field()


Expr = Num | Name | Neg | Bin | Call


# Formulas (AST only).
@dataclass(frozen=True)
class Chain:
    """a op1 b op2 c ...: a conjunction of adjacent relations, written as one chain."""

    operands: tuple[Expr, ...]
    ops: tuple[str, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class And:
    items: tuple[Formula, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Or:
    items: tuple[Formula, ...]
    span: Span | None = _span_field()


@dataclass(frozen=True)
class Not:
    item: Formula
    span: Span | None = _span_field()


@dataclass(frozen=True)
class InCell:
    partition: str
    cell: str
    span: Span | None = _span_field()


@dataclass(frozen=True)
class BoolConst:
    value: bool
    span: Span | None = _span_field()


Formula = Chain | And | Or | Not | InCell | BoolConst | Name

FUNCTIONS: dict[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "exp": math.exp, "log": math.log,
    "sqrt": math.sqrt, "abs": abs, "min": min, "max": max,
}
FUNCTION_ARITY = {"min": 2, "max": 2}


# ----------------------------------------------------------------- queries

def names(e: Expr | Formula) -> Iterator[str]:
    """Every name the tree mentions (variables, parameters, regions), in order."""
    match e:
        case Name(id=i):
            yield i
        case Num() | BoolConst() | InCell():
            return
        case Neg(arg=a):
            yield from names(a)
        case Bin(left=a, right=b):
            yield from names(a)
            yield from names(b)
        case Call(args=args):
            for a in args:
                yield from names(a)
        case Chain(operands=ops):
            for a in ops:
                yield from names(a)
        case And(items=items) | Or(items=items):
            for a in items:
                yield from names(a)
        case Not(item=a):
            yield from names(a)


def substitute(e: Expr, mapping: dict[str, Expr]) -> Expr:
    """Replace names by expressions (template arguments, renamings)."""
    match e:
        case Name(id=i):
            return mapping.get(i, e)
        case Num():
            return e
        case Neg(arg=a):
            return Neg(substitute(a, mapping), e.span)
        case Bin(op=op, left=a, right=b):
            return Bin(op, substitute(a, mapping), substitute(b, mapping), e.span)
        case Call(fn=f, args=args):
            return Call(f, tuple(substitute(a, mapping) for a in args), e.span)
    raise TypeError(f"not an expression: {e!r}")


def rename(e: Expr, mapping: dict[str, str]) -> Expr:
    return substitute(e, {k: Name(v) for k, v in mapping.items()})


class EvalError(ArithmeticError):
    def __init__(self, message: str, node: Expr):
        super().__init__(message)
        self.node = node


def evaluate(e: Expr, env: dict[str, float]) -> float:
    """Numeric value; raises EvalError (division by zero, NaN, unknown name)."""
    match e:
        case Num(value=v):
            if not math.isfinite(v):
                raise EvalError(f"the number {v} cannot be represented (it overflows a double)", e)
            return v
        case Name(id=i):
            if i not in env:
                raise EvalError(f"'{i}' has no value here", e)
            return env[i]
        case Neg(arg=a):
            return -evaluate(a, env)
        case Bin(op=op, left=a, right=b):
            x, y = evaluate(a, env), evaluate(b, env)
            try:
                r = _BINOPS[op](x, y)
            except ZeroDivisionError:
                raise EvalError("division by zero", e) from None
            except (OverflowError, ValueError) as exc:
                raise EvalError(f"arithmetic error: {exc}", e) from None
        case Call(fn=f, args=args):
            vals = [evaluate(a, env) for a in args]
            try:
                r = FUNCTIONS[f](*vals)
            except (ValueError, OverflowError, ZeroDivisionError) as exc:
                raise EvalError(f"{f}: {exc}", e) from None
        case _:
            raise TypeError(f"not an expression: {e!r}")
    if isinstance(r, complex) or math.isnan(r) or math.isinf(r):
        raise EvalError("the result is not a finite number", e)
    return float(r)


_BINOPS: dict[str, Callable[[float, float], float]] = {
    "+": lambda x, y: x + y,
    "-": lambda x, y: x - y,
    "*": lambda x, y: x * y,
    "/": lambda x, y: x / y,
    "^": lambda x, y: x ** y,
}


class NonLinear(Exception):
    """The expression is not affine in the variables."""


def linearize(e: Expr, is_var: Callable[[str], bool], env: dict[str, float]) -> tuple[dict[str, float], float]:
    """Affine form sum(c_i * v_i) + c0 with parameters evaluated through env.

    Raises NonLinear when the expression is not affine in the variables (is_var);
    raises EvalError when a constant part cannot be evaluated.
    """
    match e:
        case Num(value=v):
            return {}, v
        case Name(id=i):
            if is_var(i):
                return {i: 1.0}, 0.0
            return {}, evaluate(e, env)
        case Neg(arg=a):
            c, k = linearize(a, is_var, env)
            return {v: -x for v, x in c.items()}, -k
        case Bin(op="+" | "-", left=a, right=b):
            ca, ka = linearize(a, is_var, env)
            cb, kb = linearize(b, is_var, env)
            s = 1.0 if e.op == "+" else -1.0
            out = dict(ca)
            for v, x in cb.items():
                out[v] = out.get(v, 0.0) + s * x
            return {v: x for v, x in out.items() if x != 0.0}, ka + s * kb
        case Bin(op="*", left=a, right=b):
            ca, ka = linearize(a, is_var, env)
            cb, kb = linearize(b, is_var, env)
            if ca and cb:
                raise NonLinear()
            if not ca:
                ca, ka, cb, kb = cb, kb, ca, ka
            # now b is constant kb
            return {v: x * kb for v, x in ca.items() if x * kb != 0.0}, ka * kb
        case Bin(op="/", left=a, right=b):
            cb, kb = linearize(b, is_var, env)
            if cb:
                raise NonLinear()
            if kb == 0.0:
                raise EvalError("division by zero", e)
            ca, ka = linearize(a, is_var, env)
            return {v: x / kb for v, x in ca.items()}, ka / kb
        case Bin(op="^", left=a, right=b):
            cb, kb = linearize(b, is_var, env)
            ca, ka = linearize(a, is_var, env)
            if cb:
                raise NonLinear()
            if not ca:
                return {}, evaluate(Bin("^", Num(ka), Num(kb)), {})
            if kb == 1.0:
                return ca, ka
            if kb == 0.0:
                return {}, 1.0
            raise NonLinear()
        case Call(args=args):
            if any(_mentions_var(a, is_var) for a in args):
                raise NonLinear()
            return {}, evaluate(e, env)
    raise TypeError(f"not an expression: {e!r}")


def _mentions_var(e: Expr, is_var: Callable[[str], bool]) -> bool:
    return any(is_var(n) for n in names(e))


def is_affine(e: Expr, is_var: Callable[[str], bool], env: dict[str, float]) -> bool:
    try:
        linearize(e, is_var, env)
        return True
    except NonLinear:
        return False


# ----------------------------------------------------------------- printing

# Binding strength: higher binds tighter.
_PREC = {"+": 1, "-": 1, "*": 2, "/": 2, "neg": 3, "^": 4}


def format_number(v: float) -> str:
    """Shortest text that reads back as the same float; integers without '.0'."""
    if v == int(v) and abs(v) < 1e16:
        return str(int(v))
    return repr(v)


def to_text(e: Expr, prec: int = 0, names: dict[str, str] | None = None) -> str:
    """Canonical text with the fewest parentheses that keep the tree; `names` renames on the way."""
    match e:
        case Num(value=v):
            s = format_number(v)
            return f"({s})" if v < 0 and prec > 0 else s
        case Name(id=i):
            return i if names is None else names.get(i, i)
        case Neg(arg=a):
            s = "-" + to_text(a, _PREC["neg"], names)
            return f"({s})" if prec > _PREC["neg"] else s
        case Bin(op="^", left=a, right=b):
            s = f"{to_text(a, _PREC['^'] + 1, names)}^{to_text(b, _PREC['neg'], names)}"
            return f"({s})" if prec > _PREC["^"] else s
        case Bin(op=op, left=a, right=b):
            p = _PREC[op]
            s = f"{to_text(a, p, names)} {op} {to_text(b, p + 1, names)}"
            return f"({s})" if prec > p else s
        case Call(fn=f, args=args):
            return f"{f}({', '.join(to_text(a, 0, names) for a in args)})"
    raise TypeError(f"not an expression: {e!r}")


def formula_to_text(f: Formula, prec: int = 0) -> str:
    """Formulas: | binds loosest, then &, then not, then relations."""
    match f:
        case Chain(operands=ops, ops=rels):
            parts = [to_text(ops[0])]
            for r, o in zip(rels, ops[1:]):
                parts += [r, to_text(o)]
            s = " ".join(parts)
            return f"({s})" if prec > 3 else s
        case And(items=items):
            s = " & ".join(formula_to_text(i, 2) for i in items)
            return f"({s})" if prec > 2 else s
        case Or(items=items):
            s = " | ".join(formula_to_text(i, 1) for i in items)
            return f"({s})" if prec > 1 else s
        case Not(item=i):
            return "not " + formula_to_text(i, 4)
        case InCell(partition=p, cell=c):
            return f"in {p}.{c}"
        case BoolConst(value=v):
            return "true" if v else "false"
        case Name(id=i):
            return i
    raise TypeError(f"not a formula: {f!r}")
