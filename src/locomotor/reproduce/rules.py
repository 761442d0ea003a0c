"""Rules of agreement between a paper's figure and ours, and the verdict they give.

A rule is plain data, read from a claims table (``rule = {kind = "at_least", value = 0.8}``):

* ``within``: ``|ours - target| <= tol`` (``tol``, absolute) or ``<= rel_tol * |target|``;
* ``band``: ``low <= ours <= high``;
* ``at_least`` / ``at_most``: ``ours >= value`` / ``ours <= value``;
* ``equals``: ours is ``value`` (a flag, a count or a word);
* ``greater_than`` / ``less_than``: ours beyond another measured value, named by ``other``
  (``"metric"`` in the same run, ``"run:metric"`` in another), by at least ``margin``
  (default 0): an ordering, e.g. the drift without the rules above the drift with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

AGREES, DEVIATES, NOT_BUILT = "agrees", "deviates", "not built"
VERDICTS = (AGREES, DEVIATES, NOT_BUILT)

# Each kind and the fields it takes (required, optional).
KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "within": (("target",), ("tol", "rel_tol")),
    "band": (("low", "high"), ()),
    "at_least": (("value",), ()),
    "at_most": (("value",), ()),
    "equals": (("value",), ()),
    "greater_than": (("other",), ("margin",)),
    "less_than": (("other",), ("margin",)),
}


class RuleError(ValueError):
    """A rule that cannot be judged by: the message names the field and what was expected."""


@dataclass(frozen=True)
class Rule:
    """One rule of agreement (see the module's docstring for the kinds).

    Attributes:
        kind: One of :data:`KINDS`.
        fields: Its fields, e.g. ``{"target": 0.05, "rel_tol": 0.2}``.
    """

    kind: str
    fields: dict[str, Any]

    @classmethod
    def from_data(cls, data: Any, where: str) -> Rule:
        """The rule of a table's ``rule`` entry; ``where`` names it in errors.

        Raises:
            RuleError: An unknown kind, a missing or unknown field, or a non-number where
                a number is expected.
        """
        if not isinstance(data, dict) or "kind" not in data:
            raise RuleError(f"{where}: {data!r}: expected a table with a kind, one of "
                            f"{', '.join(KINDS)}")
        kind = data["kind"]
        if kind not in KINDS:
            raise RuleError(f"{where}.kind = {kind!r}: expected one of {', '.join(KINDS)}")
        required, optional = KINDS[kind]
        fields = {k: v for k, v in data.items() if k != "kind"}
        missing = [k for k in required if k not in fields]
        unknown = sorted(set(fields) - set(required) - set(optional))
        if missing:
            raise RuleError(f"{where}: a {kind!r} rule needs {', '.join(missing)}")
        if unknown:
            raise RuleError(f"{where}: {', '.join(unknown)}: not a field of a {kind!r} rule "
                            f"(expected {', '.join(required + optional)})")
        if kind == "within" and ("tol" in fields) == ("rel_tol" in fields):
            raise RuleError(f"{where}: a 'within' rule needs exactly one of tol, rel_tol")
        for name, value in fields.items():
            numeric = name not in ("other", "value") or kind in ("at_least", "at_most")
            if numeric and not _is_number(value):
                raise RuleError(f"{where}.{name} = {value!r}: expected a number")
            if name in ("tol", "rel_tol", "margin") and value < 0:
                raise RuleError(f"{where}.{name} = {value!r}: expected a number >= 0")
        if kind == "band" and fields["low"] > fields["high"]:
            raise RuleError(f"{where}: low = {fields['low']!r} is above high = "
                            f"{fields['high']!r}")
        if kind in ("greater_than", "less_than") and not (
                isinstance(fields["other"], str) and fields["other"]):
            raise RuleError(f"{where}.other = {fields['other']!r}: expected 'metric' or "
                            "'run:metric'")
        return cls(kind, fields)

    def describe(self) -> str:
        """The rule in words, as the report shows it, e.g. ``within 20 % of 0.05``."""
        f = self.fields
        if self.kind == "within":
            if "tol" in f:
                return f"within ±{_number(f['tol'])} of {_number(f['target'])}"
            return f"within {_number(100 * f['rel_tol'])} % of {_number(f['target'])}"
        if self.kind == "band":
            return f"between {_number(f['low'])} and {_number(f['high'])}"
        if self.kind == "at_least":
            return f"at least {_number(f['value'])}"
        if self.kind == "at_most":
            return f"at most {_number(f['value'])}"
        if self.kind == "equals":
            return f"equal to {_word(f['value'])}"
        relation = "above" if self.kind == "greater_than" else "below"
        margin = f" by at least {_number(f['margin'])}" if f.get("margin") else ""
        return f"{relation} {f['other']}{margin}"

    def judge(self, ours: Any, other: Any = None) -> tuple[str, str]:
        """The verdict on ``ours`` (and ``other``, for an ordering) and why.

        Returns:
            ``(AGREES or DEVIATES, reason)``; a missing or non-numeric value deviates.
        """
        if self.kind == "equals":
            agrees = _same(ours, self.fields["value"])
            return (AGREES if agrees else DEVIATES), f"ours {_word(ours)}, {self.describe()}"
        if not _is_number(ours) or math.isnan(ours):
            return DEVIATES, f"no value measured ({_word(ours)})"
        f = self.fields
        if self.kind == "within":
            allowed = f["tol"] if "tol" in f else f["rel_tol"] * abs(f["target"])
            agrees = abs(ours - f["target"]) <= allowed
        elif self.kind == "band":
            agrees = f["low"] <= ours <= f["high"]
        elif self.kind == "at_least":
            agrees = ours >= f["value"]
        elif self.kind == "at_most":
            agrees = ours <= f["value"]
        else:
            if not _is_number(other) or math.isnan(other):
                return DEVIATES, f"{f['other']} not measured ({_word(other)})"
            margin = f.get("margin", 0)
            agrees = (ours >= other + margin if self.kind == "greater_than"
                      else ours <= other - margin)
            return ((AGREES if agrees else DEVIATES),
                    f"ours {_number(ours)} against {_number(other)}")
        return (AGREES if agrees else DEVIATES), f"ours {_number(ours)}, {self.describe()}"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _same(ours: Any, expected: Any) -> bool:
    """Equal and of the same kind: True is not 1."""
    if isinstance(expected, bool) or isinstance(ours, bool):
        return ours is expected
    return ours == expected


def _number(value: float) -> str:
    """A number as the report writes it: 4 significant digits, no trailing zeros."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return _word(value)
    if isinstance(value, int):
        return str(value)
    return f"{value:.4g}"


def _word(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return _number(value)
    return str(value)


def format_value(value: Any) -> str:
    """A measured value as the report writes it (numbers to 4 significant digits)."""
    return _number(value) if _is_number(value) else _word(value)
