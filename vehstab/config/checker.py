"""Validation helpers: every failure is a ConfigError positioned at the offending node."""

from __future__ import annotations

import difflib
import math
from typing import Any

from vehstab.config.yaml_loader import Loader, got_text, positioned_error
from vehstab.errors import ConfigError, non_ascii_note
from vehstab.physics.checks import (MISSING, NOT_BOOLEAN, NOT_FINITE, NOT_NUMBER, NOT_POSITIVE, NOT_TRIPLE, RANGE_WHY,
                                    TOO_LARGE, Problem, message)


class Checker:
    """Validates the walked tree; every failure is a positioned `ConfigError`."""

    def __init__(self, loader: Loader, source: str) -> None:
        self.nodes, self.key_nodes, self.source = loader.nodes, loader.key_nodes, source

    def fail(self, path: str, what: str, expected: str, *, key: bool = False,
             got: str | None = None, show_got: bool = True, hint: str = "") -> ConfigError:
        """Error ``what (got X); expected Y`` at the value (or key) of `path`."""
        node, at = None, path
        if key and path in self.key_nodes:
            node = self.key_nodes[path]
        while node is None:
            if at in self.nodes:
                node = self.nodes[at]
            else:  # a missing key: point at the enclosing mapping
                cut = max(at.rfind("."), at.rfind("["))
                at = at[:cut] if cut > 0 else ""
        if got is None and show_got and at == path:
            got = got_text(node)
        return positioned_error(message(what, expected, got, hint), self.source, node, path)

    def refuse(self, problem: Problem, path: str | None = None, show_got: bool = True) -> ConfigError:
        """A ``physics.checks.Problem`` (what a constructor refuses) positioned at ``path``
        (default: the problem's own field)."""
        return self.fail(problem.path if path is None else path, problem.what, problem.expected,
                         got=problem.got, show_got=show_got, hint=problem.hint)

    def check_keys(self, mapping: dict[str, Any], prefix: str,
                   allowed: tuple[str, ...]) -> None:
        """Refuse unknown keys, suggesting the closest valid one."""
        for key in mapping:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
                hint = non_ascii_note(str(key), "the key") + (f"did you mean {close[0]!r}? " if close else "")
                raise self.fail(join_path(prefix, key), "unknown key",
                                f"one of {', '.join(allowed)}", key=True, hint=hint)

    def require(self, mapping: dict[str, Any], prefix: str, key: str, expected: str) -> Any:
        """The value of a required key."""
        if key not in mapping:
            raise self.fail(join_path(prefix, key), f"required key {key!r} is missing",
                            f"{key}: {expected}", show_got=False)
        return mapping[key]

    def number(self, value: Any, path: str, expected: str, *, positive: bool = False,
               bounds: tuple[float, float] | None = None, unit: str = "") -> float:
        """A finite float (ints accepted, bools and text refused), optionally > 0 and in
        `bounds`."""
        if isinstance(value, bool):
            raise self.fail(path, NOT_BOOLEAN, expected)
        if value is None:
            raise self.fail(path, MISSING, expected)
        if not isinstance(value, (int, float)):
            raise self.fail(path, NOT_NUMBER, expected)
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(path, TOO_LARGE, expected) from None
        if not math.isfinite(x):
            raise self.fail(path, NOT_FINITE, expected)
        if positive and x <= 0:
            raise self.fail(path, NOT_POSITIVE, expected)
        if bounds and not bounds[0] <= x <= bounds[1]:
            raise self.fail(path, RANGE_WHY,
                            f"{expected} between {bounds[0]:g} and {bounds[1]:g} {unit}")
        return x

    def angle(self, value: Any, path: str, expected: str, **limits: Any) -> float:
        """An angle in degrees: a bare number is in degrees (the config's rule, docs/
        configuration.md "Angles"), a text with its unit (``30deg``, ``30°``, ``0.5rad``) in
        that unit; then ``number``'s checks (``positive``, ``bounds``) on the degrees."""
        if isinstance(value, str):
            from vehstab.physics.angles import ANGLE_EXAMPLE, angle_text

            radians = angle_text(value)
            if radians is None:
                raise self.fail(path, "not an angle (a number, or a number and its unit)",
                                f"{expected}: a number in degrees, or with its unit, {ANGLE_EXAMPLE}")
            value = math.degrees(radians)
        return self.number(value, path, expected, **limits)

    def bounded(self, x: float, path: str, expected: str, limit: float, unit: str) -> float:
        """``x`` (already a finite number) if |x| <= ``limit``, else a positioned refusal
        (``config.magnitudes``)."""
        from vehstab.config.magnitudes import limit_text

        if abs(x) > limit:
            raise self.fail(path, RANGE_WHY, f"{expected}, {limit_text(limit, unit)}")
        return x

    def triple(self, value: Any, path: str, expected: str, item: str,
               bounds: tuple[float, float] | None = None) -> tuple[float, float, float]:
        """A list of exactly 3 positive finite numbers."""
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(path, NOT_TRIPLE, expected)
        a, b, c = (self.number(v, f"{path}[{i}]", item, positive=True, bounds=bounds,
                               unit=item.rsplit(" ", 1)[-1]) for i, v in enumerate(value))
        return a, b, c

    def vector(self, value: Any, path: str, expected: str) -> tuple[float, float, float]:
        """A list of exactly 3 finite numbers of any sign."""
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(path, NOT_TRIPLE, expected)
        a, b, c = (self.number(v, f"{path}[{i}]", expected) for i, v in enumerate(value))
        return a, b, c

    def choice(self, value: Any, path: str, options: tuple[str, ...]) -> str:
        """One of a fixed set of words."""
        if not isinstance(value, str) or value not in options:
            close = difflib.get_close_matches(str(value), options, n=1, cutoff=0.6) if isinstance(value, str) else []
            hint = (non_ascii_note(value, "the value") if isinstance(value, str) else "") + (
                f"did you mean {close[0]!r}? " if close else "")
            raise self.fail(path, "unknown value", f"one of {', '.join(options)}", hint=hint)
        return value


def join_path(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


