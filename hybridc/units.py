"""Units as products of named base units with integer powers ("m/s^2" = m^1 s^-2).

Units are symbolic: no conversion between m and km, only the check that sums and
relations compare like with like.  A number or a parameter without a unit is
polymorphic: it takes whatever unit its context needs.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Unit:
    powers: tuple[tuple[str, int], ...]  # sorted by base name, no zero powers

    @staticmethod
    def of(factors) -> Unit:
        acc: dict[str, int] = {}
        for base, p in factors:
            acc[base] = acc.get(base, 0) + p
        return Unit(tuple(sorted((b, p) for b, p in acc.items() if p)))

    def __mul__(self, other: Unit) -> Unit:
        return Unit.of(self.powers + other.powers)

    def __truediv__(self, other: Unit) -> Unit:
        return Unit.of(self.powers + tuple((b, -p) for b, p in other.powers))

    def __pow__(self, n: int) -> Unit:
        return Unit.of((b, p * n) for b, p in self.powers)

    def __str__(self) -> str:
        return format_unit(self)


DIMENSIONLESS = Unit(())
SECOND = Unit((("s", 1),))


def format_unit(u: Unit) -> str:
    """Canonical text: positive powers first, then '/' and negative ones: m/s^2, 1/s."""
    num = [(b, p) for b, p in u.powers if p > 0]
    den = [(b, -p) for b, p in u.powers if p < 0]

    def term(b: str, p: int) -> str:
        return b if p == 1 else f"{b}^{p}"

    top = "*".join(term(b, p) for b, p in num) or "1"
    return top + "".join("/" + term(b, p) for b, p in den)


def parse_unit(text: str) -> Unit:
    """Inverse of format_unit (used by importers and the IR's string fields)."""
    factors: list[tuple[str, int]] = []
    sign = 1
    token = ""
    for ch in text.replace(" ", "") + "*":
        if ch in "*/":
            if token and token != "1":
                base, _, power = token.partition("^")
                factors.append((base, sign * int(power or 1)))
            token = ""
            sign = 1 if ch == "*" else -1
        else:
            token += ch
    return Unit.of(factors)
