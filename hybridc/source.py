"""Source files and spans.

A span is a pair of character offsets into one source file; line and column are
computed only when a diagnostic is rendered, so spans stay cheap to carry around.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True, eq=False)
class SourceFile:
    """The text of one input, and where it came from (a path or a label like '<--set>')."""

    name: str
    text: str
    _line_starts: list[int] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        starts = [0]
        starts.extend(m.end() for m in re.finditer("\n", self.text))
        object.__setattr__(self, "_line_starts", starts)

    @classmethod
    def read(cls, path: str | Path) -> SourceFile:
        """Read a UTF-8 file; raises UnicodeDecodeError / OSError for the caller to report."""
        data = Path(path).read_bytes()
        return cls(str(path), data.decode("utf-8"))

    def line_col(self, offset: int) -> tuple[int, int]:
        """1-based line and column of a character offset."""
        offset = max(0, min(offset, len(self.text)))
        line = bisect.bisect_right(self._line_starts, offset) - 1
        return line + 1, offset - self._line_starts[line] + 1

    def line_text(self, line: int) -> str:
        start = self._line_starts[line - 1]
        end = self.text.find("\n", start)
        return self.text[start:] if end < 0 else self.text[start:end]

    def offset(self, line: int, column: int) -> int:
        """Character offset of a 1-based line and column."""
        line = max(1, min(line, len(self._line_starts)))
        return self._line_starts[line - 1] + column - 1


@dataclass(frozen=True)
class Span:
    """Half-open character range [start, end) in a source file."""

    file: SourceFile
    start: int
    end: int

    def __repr__(self) -> str:  # keep reprs of AST nodes short
        line, col = self.file.line_col(self.start)
        return f"<{self.file.name}:{line}:{col}>"

    @property
    def start_line_col(self) -> tuple[int, int]:
        return self.file.line_col(self.start)

    @property
    def end_line_col(self) -> tuple[int, int]:
        return self.file.line_col(self.end)

    def cover(self, other: Span | None) -> Span:
        if other is None or other.file is not self.file:
            return self
        return Span(self.file, min(self.start, other.start), max(self.end, other.end))
