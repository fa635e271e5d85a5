"""Transformation passes: small, named, pure functions Network -> Network.

The manager validates the IR after every pass and blames the pass by name when a
written-down invariant (hybridc.ir.validate) breaks.
"""

from __future__ import annotations

from collections.abc import Callable

from hybridc import diagnostics as D
from hybridc.ir.network import Network
from hybridc.ir.validate import validate

Pass = Callable[[Network], Network]
PASSES: dict[str, Pass] = {}


def register(name: str):
    def deco(fn: Pass) -> Pass:
        PASSES[name] = fn
        return fn
    return deco


def run_passes(net: Network, names: list[str] | tuple[str, ...]) -> Network:
    _load_builtin()
    for name in names:
        before, net = net, PASSES[name](net)
        if net is before:
            continue  # the pass found nothing to do
        problems = [d for d in validate(net) if d.level is D.Severity.ERROR]
        if problems:
            raise D.DiagnosticError([
                D.Diagnostic(d.code, f"after pass '{name}': {d.message}", d.span) for d in problems])
    return net


def _load_builtin() -> None:
    from hybridc.passes import flatten, partitions  # noqa: F401  (registration on import)
