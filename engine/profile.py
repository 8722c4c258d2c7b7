"""Typed access to a parsed robot profile, with errors that name the dotted field."""

from __future__ import annotations

import math
from typing import Any

from engine.errors import GeometryError


class Profile:
    """Typed access to a parsed profile, with errors that name the dotted field."""

    def __init__(self, data: dict[str, Any]) -> None:
        self._data = data

    def _get(self, dotted: str) -> Any:
        node: Any = self._data
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                raise GeometryError(f"{dotted} is missing from the robot profile")
            node = node[part]
        return node

    def number(self, dotted: str) -> float:
        value = self._get(dotted)
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise GeometryError(f"{dotted} = {value!r} must be a finite number")
        return float(value)

    def positive(self, dotted: str) -> float:
        value = self.number(dotted)
        if value <= 0:
            raise GeometryError(f"{dotted} = {value} must be > 0")
        return value

    def choice(self, dotted: str, options: tuple[str, ...]) -> str:
        value = self._get(dotted)
        if value not in options:
            raise GeometryError(f"{dotted} = {value!r} must be one of {', '.join(options)}")
        return str(value)

    def floats(self, dotted: str, count: int) -> list[float]:
        value = self._get(dotted)
        if not isinstance(value, list) or len(value) != count:
            raise GeometryError(f"{dotted} = {value!r} must be a list of {count} numbers")
        out = []
        for i, item in enumerate(value):
            if (
                isinstance(item, bool)
                or not isinstance(item, int | float)
                or not math.isfinite(item)
            ):
                raise GeometryError(f"{dotted}[{i}] = {item!r} must be a finite number")
            out.append(float(item))
        return out

    def range_deg(
        self, dotted: str, lowest: float = -180.0, highest: float = 180.0
    ) -> tuple[float, float]:
        """An increasing [low, high] pair in degrees within [lowest, highest], returned in rad."""
        low, high = self.floats(dotted, 2)
        if not lowest <= low < high <= highest:
            raise GeometryError(
                f"{dotted} = [{low}, {high}] must be increasing within [{lowest:g}, {highest:g}]"
            )
        return math.radians(low), math.radians(high)
