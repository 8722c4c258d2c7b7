"""The studio's one JSON reader, for motion files and request bodies alike: UTF-8, each key once.

Python's `json` lets the last of two equal keys win, and takes ``NaN``, ``Infinity`` and
``1e999``; a motion file or request body that says a key twice is ambiguous and is refused
here. The non-finite numbers are read as floats, so that the schema, which refuses them,
names the field they were given for. Whatever the text, the reader raises `JsonTextError` and
nothing else: not Python's RecursionError for deep nesting, not ValueError for an integer of
5,000 digits, not a later UnicodeEncodeError for a lone surrogate (``"\\ud800"``).
"""

from __future__ import annotations

import json
import re
from typing import Any

from engine.errors import IxiError

_SURROGATE_ESCAPE = re.compile(rb"\\u[dD][89a-fA-F]")
"""The escape of a UTF-16 surrogate: only a text with one can hold a lone surrogate."""


class JsonTextError(IxiError):
    """A text is not JSON the studio reads; the message says where and why."""


def parse_json(data: bytes) -> Any:
    """The JSON value of ``data``: UTF-8 text, every object's keys distinct, strings valid
    Unicode. `JsonTextError` names the first problem (with its line and column for syntax)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise JsonTextError(f"byte {exc.start} is not UTF-8: {exc.reason}") from None
    try:
        value = json.loads(text, object_pairs_hook=_object)
    except json.JSONDecodeError as exc:
        raise JsonTextError(
            f"not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}"
        ) from None
    except JsonTextError:
        raise
    except RecursionError:
        raise JsonTextError("not readable JSON: arrays and objects nested too deeply") from None
    except ValueError as exc:  # an integer too long to convert
        raise JsonTextError(f"not readable JSON: {exc}") from None
    if _SURROGATE_ESCAPE.search(data):
        _check_unicode(value)
    return value


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object; a key given twice is an error, not "the last one wins"."""
    result: dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise JsonTextError(f"the key {json.dumps(key)} appears twice in one JSON object")
        result[key] = value
    return result


def _check_unicode(value: Any) -> None:
    """Refuse a string (or key) holding a lone surrogate: no file can store it as UTF-8."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            stack.extend(item.keys())
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
        elif isinstance(item, str):
            try:
                item.encode("utf-8")
            except UnicodeEncodeError:
                raise JsonTextError(
                    f"the string {json.dumps(item[:40])} holds a lone UTF-16 surrogate "
                    "(a \\uD800-\\uDFFF escape without its pair)"
                ) from None
