"""json.loads that remembers on which line every object and array starts, for errors naming a line."""

from __future__ import annotations

import bisect
import json
import json.decoder
import json.scanner
from typing import Any


class LinedDict(dict):
    """A JSON object and the 1-based line of its opening brace."""

    line: int | None = None


class LinedList(list):
    """A JSON array and the 1-based line of its opening bracket."""

    line: int | None = None


class BadConstant(str):
    """NaN / Infinity / -Infinity: not JSON (RFC 8259); kept so the reader can name the field."""


def loads_with_lines(text: str) -> Any:
    newlines = [i for i, ch in enumerate(text) if ch == "\n"]
    decoder = json.JSONDecoder(parse_constant=BadConstant)

    def parse_object(s_and_end, strict, scan_once, object_hook, object_pairs_hook, memo=None, *rest):
        _, end = s_and_end
        obj, after = json.decoder.JSONObject(s_and_end, strict, scan_once, None, None, memo)
        lined = LinedDict(obj)
        lined.line = bisect.bisect_left(newlines, end - 1) + 1
        return lined, after

    def parse_array(s_and_end, scan_once, *rest):
        _, end = s_and_end
        values, after = json.decoder.JSONArray(s_and_end, scan_once)
        lined = LinedList(values)
        lined.line = bisect.bisect_left(newlines, end - 1) + 1
        return lined, after

    decoder.parse_object = parse_object  # type: ignore[assignment]
    decoder.parse_array = parse_array  # type: ignore[assignment]
    decoder.scan_once = json.scanner.py_make_scanner(decoder)  # the C scanner ignores parse_object
    return decoder.decode(text)
