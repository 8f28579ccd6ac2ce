"""The one error every mission file reader raises."""

from __future__ import annotations


class MissionFileError(ValueError):
    """A mission file that cannot be read; names the line (1-based) and field that are wrong."""

    def __init__(self, message: str, *, line: int | None = None, field: str | None = None,
                 source: str | None = None) -> None:
        self.message = message
        self.line = line
        self.field = field
        self.source = source
        where = []
        if source:
            where.append(source)
        if line is not None:
            where.append(f"line {line}")
        if field:
            where.append(f"field {field}")
        super().__init__(f"{', '.join(where)}: {message}" if where else message)

    def with_source(self, source: str) -> MissionFileError:
        return MissionFileError(self.message, line=self.line, field=self.field, source=source)
