"""The simulator's JSON-lines log of true state and events (one object per line, flushed)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any


class JsonLog:
    def __init__(self, path: str | Path) -> None:
        self._file: IO[str] | None = open(path, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()

    def write(self, record: dict[str, Any]) -> None:
        if self._file is not None:
            self._file.write(json.dumps(record, separators=(",", ":")) + "\n")
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
