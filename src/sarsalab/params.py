"""Parameter records: the one home of each parameter's default, help text and allowed values.

A learner family's parameters are a frozen dataclass whose fields are made by
:func:`param`: the field's default is the parameter's default, and its metadata holds what
the command line and the checks need (the help text, the range or the choices, how
messages name it, the option's other spellings).  The record's ``__post_init__`` calls
:func:`check_fields`, which checks every such field in declaration order with the messages
of :mod:`sarsalab.validation`; checks that tie fields together stay in the record's own
``__post_init__``.  The command line reads the same metadata (``sarsalab.cli.common.
add_record_options``), so a default or a range is written once, here, and a new field
with a :func:`param` is a new option.

Nothing here knows a learner: it imports only :mod:`sarsalab.validation`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

import numpy as np

from sarsalab.validation import ConfigError, check_choice, check_int, check_range

__all__ = ["Spec", "check_fields", "default_of", "param", "spec_of", "specs"]


@dataclass(frozen=True)
class Spec:
    """What one record field needs besides its default.

    ``kind`` is ``"float"``, ``"int"``, ``"bool"`` or ``"choice"``; ``lo`` / ``hi`` (with
    ``lo_open`` / ``hi_open``) bound a number (``None``: unbounded), ``choices`` the names a
    choice takes (``plural`` how its message names them); ``label`` is how messages name the
    field (default its name); ``aliases`` are the command line's other spellings of its
    option (``--lambda`` for ``lam``)."""

    help: str
    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    plural: str | None = None
    label: str | None = None
    aliases: tuple[str, ...] = ()

    def allowed(self) -> str:
        """The allowed values in words, as a help text gives them."""
        if self.kind == "choice":
            return "one of: " + ", ".join(self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.lo is None and self.hi is None:
            return "any number"
        left = "(" if self.lo_open or self.lo is None else "["
        right = ")" if self.hi_open or self.hi is None else "]"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"in {left}{lo}, {hi}{right}"


def param(
    default: Any,
    help: str,  # noqa: A002 - the name argparse gives it
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: Iterable[str] | None = None,
    plural: str | None = None,
    label: str | None = None,
    aliases: tuple[str, ...] = (),
) -> Any:
    """A record field with its default and :class:`Spec` (the kind from the default's
    type, or ``"choice"`` when ``choices`` are given; an integer's ``lo`` defaults to 0)."""
    if choices is not None:
        kind = "choice"
    elif isinstance(default, bool):
        kind = "bool"
    elif isinstance(default, int):
        kind = "int"
        lo = 0 if lo is None else lo
    elif isinstance(default, float):
        kind = "float"
    else:
        raise TypeError(f"param: no kind for a default of type {type(default).__name__}")
    spec = Spec(help, kind, lo, hi, lo_open, hi_open, tuple(choices or ()), plural, label,
                tuple(aliases))  # fmt: skip
    if kind == "choice" and default not in spec.choices:
        raise ValueError(f"param: default {default!r} is not one of {spec.choices}")
    return field(default=default, metadata={"spec": spec})


def specs(record: Any) -> dict[str, Spec]:
    """Every :func:`param` field of a record (class or instance), by name, in order."""
    return {f.name: f.metadata["spec"] for f in fields(record) if "spec" in f.metadata}


def spec_of(record: Any, name: str) -> Spec:
    try:
        return specs(record)[name]
    except KeyError:
        raise KeyError(f"{getattr(record, '__name__', type(record).__name__)} has no "
                       f"parameter {name!r}") from None  # fmt: skip


def default_of(record: Any, name: str) -> Any:
    """The default of one field of a record (class or instance)."""
    for f in fields(record):
        if f.name == name:
            if f.default is MISSING:
                raise KeyError(f"{name} has no default")
            return f.default
    raise KeyError(f"no field {name!r}")


def check_fields(record: Any) -> None:
    """Check every :func:`param` field of a frozen record instance, in order, naming the
    field and the allowed values; booleans (NumPy's too) are stored as ``bool``."""
    for name, spec in specs(record).items():
        value = getattr(record, name)
        label = spec.label or name
        if spec.kind == "choice":
            check_choice(label, value, spec.choices, spec.plural)
        elif spec.kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ConfigError(f"{label} must be true or false, got {value!r}")
            object.__setattr__(record, name, bool(value))
        elif spec.kind == "int":
            check_int(label, value, int(spec.lo), None if spec.hi is None else int(spec.hi))
        else:
            check_range(label, value, spec.lo, spec.hi, lo_open=spec.lo_open,
                        hi_open=spec.hi_open)  # fmt: skip
