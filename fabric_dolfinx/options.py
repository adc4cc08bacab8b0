"""Case settings: frozen dataclasses whose fields declare their unit, range, choices and help.

A case's config is an :class:`Options` subclass. Each field is made with :func:`option`; from
those declarations the config validates itself on construction (``ValueError`` naming the field,
its allowed range and unit, and the value), generates its command-line arguments
(:meth:`Options.add_arguments`, :meth:`Options.from_args`) and writes itself back as arguments
(:meth:`Options.cli_args`), so a default, a range or a choice list lives in one place.

Flags: ``--`` + the field name with ``_`` → ``-``; a boolean that defaults to False is a switch
``--name``, one that defaults to True is ``--no-name``. On the command line numbers are parsed
here (not by argparse), so a bad value gets the same message as from code.
"""
from __future__ import annotations

import argparse
import dataclasses
import math

from . import checks

def option(default, help: str, *, unit: str = "", lo=-math.inf, hi=math.inf, lo_open=False,
           hi_open=False, choices=None, integer=False, optional=False, numbers=False,
           pairs=False, parse=None, flag=None, cli=True):
    """A config field.

    default : the default value; help : one line for --help and the docs; unit : e.g. "m";
    lo, hi, lo_open, hi_open : the allowed interval of a number (or of each of ``numbers``);
    choices : the allowed values (a str field); integer : an int field; optional : None allowed
    (then meaning "derived", said in ``help``); numbers : a tuple of numbers (nargs="*");
    pairs : a tuple of (key, value) string pairs (``--flag KEY VALUE``, repeatable);
    parse : callable(value) -> value for custom fields (command-line text or a value from code;
    ValueError for bad input); flag : the command-line flag when it differs from the name;
    cli : False keeps the field out of the command line (set from code only)."""
    if choices is not None:
        kind = "choice"
    elif parse is not None:
        kind = "custom"
    elif isinstance(default, bool):
        kind = "boolean"
    elif pairs:
        kind = "pairs"
    elif numbers:
        kind = "numbers"
    elif integer:
        kind = "integer"
    else:
        kind = "number"
    if kind in ("number", "integer", "numbers") and not (math.isfinite(lo) and math.isfinite(hi)):
        # a value without bounds can exhaust memory or time (a mesh of 1e9 cells, a hold of
        # 1e300 s): every number a config takes has a finite range
        raise TypeError(f"option {help!r}: a number needs a finite range, got [{lo}, {hi}]")
    meta = dict(kind=kind, help=help, unit=unit, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                choices=tuple(choices) if choices is not None else None, optional=optional,
                parse=parse, flag=flag, cli=cli)
    return dataclasses.field(default=default, metadata={"option": meta})


def _meta(f):
    return f.metadata.get("option")


def _check_value(name, m, value):
    """The value of one field, checked and normalised (float, int, tuple ...)."""
    if value is None and m["optional"]:
        return None
    kind = m["kind"]
    rng = dict(lo_open=m["lo_open"], hi_open=m["hi_open"], unit=m["unit"])
    if kind == "number":
        return checks.number(name, value, m["lo"], m["hi"], **rng)
    if kind == "integer":
        return checks.integer(name, value, m["lo"], m["hi"], unit=m["unit"])
    if kind == "choice":
        return checks.choice(name, value, m["choices"])
    if kind == "boolean":
        return checks.boolean(name, value)
    if kind == "numbers":
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            raise ValueError(f"{name} must be a sequence of numbers, got {value!r}")
        return tuple(checks.number(f"{name} (each)", v, m["lo"], m["hi"], **rng) for v in value)
    if kind == "pairs":
        try:
            out = tuple((str(k), None if v is None else str(v)) for k, v in value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a sequence of (key, value) pairs, got {value!r}") from None
        return out
    return m["parse"](value)


class Options:
    """Base of the case configs (use with ``@dataclasses.dataclass(frozen=True)``)."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            m = _meta(f)
            if m is not None:
                object.__setattr__(self, f.name, _check_value(f.name, m, getattr(self, f.name)))
        self.check()

    def check(self):
        """Checks between fields (a subclass adds its own); ValueError naming them."""

    def validate(self):
        """The config (it was validated when made)."""
        return self

    def replace(self, **changes):
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        """Every field, JSON-friendly (for results.json)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, tuple):
                v = [list(x) if isinstance(x, tuple) else x for x in v]
            out[f.name] = v
        return out

    # ----------------------------------------------------------------------- command line
    @classmethod
    def _flag(cls, f) -> str:
        m = _meta(f)
        if m["flag"]:
            return m["flag"]
        name = f.name.replace("_", "-")
        if m["kind"] == "boolean" and f.default is True:
            return f"--no-{name}"
        return f"--{name}"

    @classmethod
    def _cli_fields(cls):
        return [f for f in dataclasses.fields(cls) if _meta(f) is not None and _meta(f)["cli"]]

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser):
        """One argument per command-line field; every value stays text until :meth:`from_args`."""
        for f in cls._cli_fields():
            m = _meta(f)
            flag, unit = cls._flag(f), m["unit"]
            text = m["help"] + (f" [{unit}]" if unit else "")
            if m["kind"] == "number" or m["kind"] == "integer" or m["kind"] == "numbers":
                lo = "-inf" if m["lo"] == -math.inf else f"{m['lo']:g}"
                hi = "inf" if m["hi"] == math.inf else f"{m['hi']:g}"
                lo_b = "(" if m["lo_open"] or m["lo"] == -math.inf else "["
                hi_b = ")" if m["hi_open"] or m["hi"] == math.inf else "]"
                text += f", in {lo_b}{lo}, {hi}{hi_b}"
            if m["kind"] == "boolean":
                parser.add_argument(flag, dest=f.name, action="store_const", const=not f.default,
                                    default=f.default, help=text)
                continue
            default = f.default
            shown = "derived" if default is None else (
                " ".join(f"{x:g}" for x in default) if m["kind"] == "numbers" else default)
            text += f" (default {shown})"
            kw = dict(dest=f.name, default=argparse.SUPPRESS, help=text.replace("%", "%%"))
            if m["kind"] == "choice":          # checked by the config: a bad value is not usage
                kw["metavar"] = "{" + ",".join(str(c) for c in m["choices"]) + "}"
            elif m["kind"] == "numbers":
                kw["nargs"] = "*"
            elif m["kind"] == "pairs":
                kw.update(nargs=2, action="append", metavar=("KEY", "VALUE"))
            else:
                kw["metavar"] = unit.replace(" ", "") or ("N" if m["kind"] == "integer" else "X")
            parser.add_argument(flag, **kw)

    @classmethod
    def cli_defaults(cls) -> dict:
        """The command-line defaults by option key (the flag without ``--``, ``-`` → ``_``;
        ``no_name`` keys False for switches that default to True), as a sweep names options."""
        out = {}
        for f in cls._cli_fields():
            key = cls._flag(f)[2:].replace("-", "_")
            out[key] = False if key != f.name and _meta(f)["kind"] == "boolean" else f.default
        return out

    @classmethod
    def from_args(cls, namespace):
        """The config of parsed command-line arguments (text converted and checked here)."""
        values = vars(namespace)
        flags = {f.name: cls._flag(f) for f in cls._cli_fields()}
        try:
            kw = {}
            for f in cls._cli_fields():
                if f.name not in values:
                    continue
                m, v = _meta(f), values[f.name]
                if m["kind"] == "boolean":
                    kw[f.name] = bool(v)
                elif m["kind"] == "pairs":
                    kw[f.name] = tuple((k, None if val == "" else val) for k, val in v)
                elif m["kind"] == "numbers":
                    kw[f.name] = tuple(_parse_number(f"{f.name} (each)", m, x) for x in v)
                elif m["kind"] in ("number", "integer"):
                    kw[f.name] = _parse_number(f.name, m, v)
                else:
                    kw[f.name] = v
            return cls(**kw)
        except ValueError as e:
            name = str(e).split(" ", 1)[0]
            raise ValueError(f"{flags[name]}: {e}" if name in flags else str(e)) from None

    def cli_args(self) -> list:
        """Command-line arguments that make this config (only the fields not at their default)."""
        out = []
        for f in self._cli_fields():
            m, v = _meta(f), getattr(self, f.name)
            if v == f.default or (isinstance(f.default, tuple) and tuple(v) == f.default):
                continue
            flag = self._flag(f)
            if m["kind"] == "boolean":
                out.append(flag)
            elif m["kind"] == "numbers":
                out += [flag] + [repr(float(x)) for x in v]
            elif m["kind"] == "pairs":
                for k, val in v:
                    out += [flag, k, "" if val is None else val]
            else:
                out += [flag, repr(v) if isinstance(v, float) else str(v)]
        return out


def _parse_number(name, m, text):
    """Command-line text -> int or float; 'none' -> None for optional fields; text that is no
    number gets the field's own message (name, range, unit)."""
    if not isinstance(text, str):
        return text
    if m["optional"] and text.strip().lower() in ("none", "derived", ""):
        return None
    try:
        return int(text) if m["kind"] == "integer" else float(text)
    except ValueError:
        single = dict(m, kind="integer" if m["kind"] == "integer" else "number", optional=False)
        return _check_value(name, single, text)          # raises, naming the range
