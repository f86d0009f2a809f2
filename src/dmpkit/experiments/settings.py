"""The settable parameters of the experiments of ``dmpkit reproduce``, declared once per experiment.

Each experiment class lists what a user may change in a class attribute ``settings``, a tuple of
:class:`Setting`: the name on the command line (``--set tempo_bpm=90``), its type, default, range
and a one-line help. The same declaration checks the ``--set NAME=VALUE`` text, builds the list of
``dmpkit reproduce NAME --help`` and names what ``results.json`` records. An experiment that runs
seeded trials names, in ``seeds_setting``, the setting that ``--seeds N`` sets; one that runs none
leaves it ``None`` and ``--seeds`` is refused for it.

Example::

    from dmpkit.experiments.registry import experiment_class
    from dmpkit.experiments.settings import parse_assignments
    cls = experiment_class("drumming")
    params = parse_assignments(cls, ["tempo_bpm=90"])   # {"tempo": 90.0}
    experiment = cls(quick=True, **params)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

KINDS = ("float", "int", "bool", "floats")
"""The types a setting may have: a number, a whole number, yes/no, a comma-separated list."""

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


@dataclass(frozen=True)
class Setting:
    """One parameter of an experiment that ``--set NAME=VALUE`` may change.

    Attributes
    ----------
    name : str
        The name on the command line and in ``results.json``.
    kind : str
        One of :data:`KINDS`.
    default : object
        The value used when it is not set; ``None`` where the default depends on ``--quick``
        (``default_text`` then says which).
    help : str
        One line: what it is, with its unit.
    low, high : float, optional
        Closed range of the value (of each value, for ``floats``); ``None`` for no bound.
    param : str, optional
        The experiment constructor's keyword (default: ``name``).
    attr : str, optional
        The experiment's attribute holding the value used (default: ``param``); a dotted path
        (``task.seed``) reaches into an attribute.
    default_text : str
        How the default is shown where it is not a plain value (e.g. "12 (quick: 3)").
    open_low, open_high : bool
        Whether ``low`` / ``high`` themselves are excluded.
    """

    name: str
    kind: str
    default: Any
    help: str
    low: float | None = None
    high: float | None = None
    param: str | None = None
    attr: str | None = None
    default_text: str = ""
    open_low: bool = False
    open_high: bool = False

    def __post_init__(self) -> None:
        """Check the kind."""
        if self.kind not in KINDS:
            raise ValueError(f"Setting {self.name}: kind must be one of {KINDS}, got {self.kind!r}")

    @property
    def keyword(self) -> str:
        """The constructor keyword this setting fills."""
        return self.param or self.name

    @property
    def attribute(self) -> str:
        """The experiment attribute that holds the value used."""
        return self.attr or self.keyword

    def range_text(self) -> str:
        """Return the allowed values in words ("[0, 1]", "> 0", "true/false")."""
        if self.kind == "bool":
            return "true/false"
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            left = "(" if self.open_low else "["
            right = ")" if self.open_high else "]"
            return f"{left}{lo:g}, {hi:g}{right}"
        if lo is not None:
            return f"{'>' if self.open_low else '>='} {lo:g}"
        if hi is not None:
            return f"{'<' if self.open_high else '<='} {hi:g}"
        return "any"

    def shown_default(self) -> str:
        """Return the default as ``--help`` shows it."""
        if self.default_text:
            return self.default_text
        if self.kind == "floats":
            return ",".join(f"{v:g}" for v in self.default)
        if self.kind == "bool":
            return "true" if self.default else "false"
        return f"{self.default:g}" if isinstance(self.default, float) else str(self.default)

    def parse(self, text: str) -> Any:
        """Return the value of ``text`` checked against the type and range.

        Raises
        ------
        ValueError
            Naming the setting, what was given and what is allowed.
        """
        expected = {
            "float": "a number",
            "int": "a whole number",
            "bool": "true or false",
            "floats": "numbers separated by commas",
        }[self.kind]
        bad = ValueError(
            f"--set {self.name}: expected {expected} ({self.range_text()}), got {text!r}"
        )
        token = text.strip()
        if self.kind == "bool":
            if token.lower() in _TRUE:
                return True
            if token.lower() in _FALSE:
                return False
            raise bad
        parts = [p.strip() for p in token.split(",")] if self.kind == "floats" else [token]
        values = []
        for part in parts:
            try:
                value = int(part) if self.kind == "int" else float(part)
            except ValueError:
                raise bad from None
            if not math.isfinite(value) or not self._in_range(value):
                raise bad
            values.append(value)
        if self.kind == "floats":
            if not values:
                raise bad
            return tuple(values)
        return values[0]

    def _in_range(self, value: float) -> bool:
        if self.low is not None and (value < self.low or (self.open_low and value == self.low)):
            return False
        return not (
            self.high is not None and (value > self.high or (self.open_high and value == self.high))
        )


def settings_of(cls: type) -> tuple[Setting, ...]:
    """Return the settings an experiment class declares (none where it declares nothing)."""
    declared = getattr(cls, "settings", ())
    if not all(isinstance(s, Setting) for s in declared):
        raise TypeError(f"{cls.__name__}.settings must be a tuple of Setting")
    return tuple(declared)


def setting_names(cls: type) -> tuple[str, ...]:
    """Return the names ``--set`` accepts for an experiment class."""
    return tuple(s.name for s in settings_of(cls))


def split_assignment(text: str) -> tuple[str, str]:
    """Split ``NAME=VALUE`` (``ValueError`` for text without ``=`` or without a name)."""
    if not isinstance(text, str) or "=" not in text:
        raise ValueError(f"--set: expected NAME=VALUE, got {text!r}")
    name, value = text.split("=", 1)
    name = name.strip()
    if not name:
        raise ValueError(f"--set: expected NAME=VALUE, got {text!r}")
    return name, value


def parse_assignments(cls: type, assignments: Sequence[str]) -> dict[str, Any]:
    """Return constructor keywords for ``NAME=VALUE`` texts, checked against ``cls.settings``.

    Raises
    ------
    ValueError
        For text that is not ``NAME=VALUE``, a name the experiment does not declare (the message
        lists the valid names), a value of the wrong type or out of range, or a name set twice.
    """
    by_name = {s.name: s for s in settings_of(cls)}
    params: dict[str, Any] = {}
    seen: set[str] = set()
    for text in assignments:
        name, value = split_assignment(text)
        if name not in by_name:
            valid = ", ".join(by_name) or "none"
            raise ValueError(
                f"--set: {getattr(cls, 'name', cls.__name__)} has no setting {name!r}; "
                f"valid names: {valid}"
            )
        if name in seen:
            raise ValueError(f"--set: {name} is given twice")
        seen.add(name)
        setting = by_name[name]
        params[setting.keyword] = setting.parse(value)
    return params


def seeds_keyword(cls: type) -> str:
    """Return the constructor keyword ``--seeds N`` sets.

    Raises
    ------
    ValueError
        Where the experiment runs no seeded trials.
    """
    name = getattr(cls, "seeds_setting", None)
    if name is None:
        raise ValueError(
            f"--seeds: {getattr(cls, 'name', cls.__name__)} runs no seeded trials "
            "(it takes no number of seeds)"
        )
    by_name = {s.name: s for s in settings_of(cls)}
    return by_name[name].keyword


def used_settings(experiment: Any) -> dict[str, Any]:
    """Return every declared setting of a configured experiment with the value it runs with."""
    used = {}
    for s in settings_of(type(experiment)):
        value = experiment
        for part in s.attribute.split("."):
            value = getattr(value, part)
        if s.kind == "floats":
            value = [float(v) for v in value]
        elif s.kind == "float":
            value = float(value)
        elif s.kind == "int":
            value = int(value)
        else:
            value = bool(value)
        used[s.name] = value
    return used


def settings_help(cls: type) -> str:
    """Return the ``--help`` text listing an experiment's settings, one line each."""
    name = getattr(cls, "name", cls.__name__)
    declared = settings_of(cls)
    if not declared:
        return f"{name}: no settings"
    lines = [f"{name} settings (--set NAME=VALUE):"]
    width = max(len(s.name) for s in declared)
    for s in declared:
        lines.append(
            f"  {s.name:<{width}}  {s.help} [default {s.shown_default()}; {s.range_text()}]"
        )
    seeds = getattr(cls, "seeds_setting", None)
    lines.append(
        f"  --seeds N sets {seeds}" if seeds else "  --seeds: not accepted (no seeded trials)"
    )
    return "\n".join(lines)
