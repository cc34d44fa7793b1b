"""The validation framework of the structured configs (app/schema.py declares with it).

A field declares its allowed values in its dataclass metadata with :func:`bounded` (an interval),
:func:`integer`, :func:`choice` (an enumeration) or :func:`unbounded` (explicitly any value). An
interval bound is a number or a reference to other fields: a dotted path
(``"mission.r_sundive_AU"``), a difference of two terms (``"1.0 - spacecraft.mu_s"``) or a
:class:`Derived` value computed from the config; :func:`walk` collects the declarations of a root
dataclass and :func:`ordered` puts each field after the fields it refers to. The few checks that
are not a range of one field are small functions registered with :func:`rule`.
:func:`check_config` runs it all on a composed config, skipping the sections that the config's
mode does not read.

The reasons for keeping this framework rather than pydantic are in
docs/design/config-validation.md.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from omegaconf import DictConfig


class ConfigError(ValueError):
    """An invalid configuration value: names the field, the value and the allowed range."""


def fail(path: str, value: Any, allowed: str) -> None:
    raise ConfigError(f"{path}={value!r} is invalid: allowed {allowed}")


CHECK = "check"  # metadata key of a field's declaration (Range | Integer | Choice | Unbounded)
MISSING = object()  # what lookup returns for a section or field absent from a config


def lookup(node, path: str):
    """``node.a.b`` for ``path="a.b"`` in a DictConfig / dict / dataclass; MISSING where absent."""
    for name in path.split("."):
        if isinstance(node, (DictConfig, dict)):
            if name not in node:
                return MISSING
            node = node[name]
        else:
            node = getattr(node, name, MISSING)
            if node is MISSING:
                return MISSING
    return node


# --- declarations of the allowed values ---------------------------------------------------------


@dataclass(frozen=True)
class Derived:
    """A bound computed from the config, ``fn(cfg) -> number``,
    checked after the fields ``refs``."""

    fn: Callable
    refs: tuple

    def __call__(self, cfg) -> float | None:
        try:
            v = self.fn(cfg)
        except (
            AttributeError,
            KeyError,
        ):  # a section absent from the config: nothing to compare with
            return None
        return None if v is None else float(v)


Bound = float | str | Derived  # a number, a dotted field path, "a - b" of those, or Derived


def _terms(bound: Bound) -> tuple:
    if isinstance(bound, Derived):
        return (bound,)
    if not isinstance(bound, str):
        return (float(bound),)
    out = []
    for t in bound.split(" - "):
        t = t.strip()
        try:
            out.append(float(t))
        except ValueError:
            out.append(t)
    return tuple(out)


def _resolve(bound: Bound, cfg) -> float | None:
    """The value of a bound in a config; None where a referenced field is null or absent."""
    vals = []
    for t in _terms(bound):
        v = t if isinstance(t, float) else (t(cfg) if isinstance(t, Derived) else lookup(cfg, t))
        if v is None or v is MISSING:
            return None
        vals.append(float(v))
    out = vals[0]
    for v in vals[1:]:
        out = out - v
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not math.isnan(value)


class _Spec:
    """What a field's metadata[CHECK] holds: ``check(path, value, cfg)`` raises ConfigError."""

    def refs(self) -> tuple[str, ...]:
        """The fields that this declaration's bounds refer to."""
        return ()


@dataclass(frozen=True)
class Range(_Spec):
    """An interval: ``(lo, hi)``, ``[lo, hi)``, ... (bounds may refer to other fields); ``note``
    (text, or ``cfg -> text``) follows the range in the message."""

    lo: Bound
    hi: Bound
    lo_incl: bool = False
    hi_incl: bool = False
    note: Any = ""

    def refs(self) -> tuple[str, ...]:
        out = []
        for b in (self.lo, self.hi):
            for t in _terms(b):
                out += [t] if isinstance(t, str) else list(t.refs) if isinstance(t, Derived) else []
        return tuple(dict.fromkeys(out))

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        lo, hi = _resolve(self.lo, cfg), _resolve(self.hi, cfg)
        if lo is None or hi is None:
            return  # a referenced field is null / absent: nothing to compare with
        ok = (
            _is_number(value)
            and (value >= lo if self.lo_incl else value > lo)
            and (value <= hi if self.hi_incl else value < hi)
        )
        if not ok:
            note = self.note(cfg) if callable(self.note) else self.note
            interval = f"{'[' if self.lo_incl else '('}{lo}, {hi}{']' if self.hi_incl else ')'}"
            fail(path, value, f"{interval} {note}" if note else interval)


@dataclass(frozen=True)
class Integer(_Spec):
    """An integer ``>= min`` (and ``<= max`` where given; even where ``even``);
    ``note`` explains it."""

    min: int
    max: int | None = None
    even: bool = False
    note: str = ""

    def allowed(self) -> str:
        if self.max is not None:
            text = f"an integer in [{self.min}, {self.max}]"
        else:
            text = f"an {'even ' if self.even else ''}integer >= {self.min}"
        return f"{text} {self.note}" if self.note else text

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        if (
            isinstance(value, bool)
            or not isinstance(value, int)
            or value < self.min
            or (self.max is not None and value > self.max)
            or (self.even and value % 2)
        ):
            fail(path, value, self.allowed())


@dataclass(frozen=True)
class Choice(_Spec):
    """One of ``options`` (``joined``: the message lists them comma-separated instead of as a
    tuple)."""

    options: tuple
    joined: bool = False

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        if value not in self.options:
            fail(path, value, f"one of {', '.join(self.options) if self.joined else self.options}")


@dataclass(frozen=True)
class Unbounded(_Spec):
    """Explicitly any value (``why`` says so), e.g. a PRNG seed."""

    why: str

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        return None


def _declared(
    default,
    spec,
    *,
    each: bool = False,
    value: Callable | None = None,
    after: tuple = (),
    gene: tuple | None = None,
):
    md = {CHECK: spec, "each": each, "value": value, "after": tuple(after), "gene": gene}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=md)
    return field(default=default, metadata=md)


def bounded(
    default: Any,
    lo: Bound,
    hi: Bound,
    *,
    lo_incl: bool = False,
    hi_incl: bool = False,
    each: bool = False,
    value: Callable | None = None,
    after: tuple = (),
    gene: tuple | None = None,
    note: Any = "",
) -> Any:
    """A number in an interval (null passes where the field is Optional).

    each: the field is a list and every element must lie in the interval; value: ``cfg -> number``,
    the effective value to check instead of the field's own (checked after the fields named in
    ``after``); gene: ``(index, label)`` of the genome gene that this field fixes
    (schema.validate_launch_genes); note: text (or ``cfg -> text``) after the allowed range in the
    error message.
    """
    return _declared(
        default,
        Range(lo, hi, lo_incl, hi_incl, note),
        each=each,
        value=value,
        after=after,
        gene=gene,
    )


def integer(
    default: int, min: int, *, max: int | None = None, even: bool = False, note: str = ""
) -> Any:
    return _declared(default, Integer(min, max, even, note))


def choice(default: Any, options: tuple, *, joined: bool = False) -> Any:
    return _declared(default, Choice(tuple(options), joined))


def unbounded(default: Any, why: str) -> Any:
    return _declared(default, Unbounded(why))


_RULES: dict[type, list[Callable]] = {}


def rule(cls: type) -> Callable[[Callable], Callable]:
    """Register ``fn(section, prefix)``: a check of ``cls`` that is not one field's range
    (runs after the ranges)."""

    def register(fn):
        _RULES.setdefault(cls, []).append(fn)
        return fn

    return register


# --- validation: walks the declarations ----------------------------------------------------------


@dataclass(frozen=True)
class Declared:
    """One declared field of the schema: its dotted path and what its metadata says."""

    path: str
    spec: _Spec  # Range | Integer | Choice | Unbounded
    optional: bool  # null passes (the field is Optional)
    each: bool = False
    value: Callable | None = None
    after: tuple = ()
    gene: tuple | None = None

    @property
    def deps(self) -> tuple[str, ...]:
        return tuple(self.spec.refs()) + tuple(self.after)


def walk(cls: type, prefix: str = ""):
    """(declared fields, (section class, prefix) pairs) of a schema dataclass,
    in declaration order."""
    hints = typing.get_type_hints(cls)
    fields_, sections = [], [(cls, prefix)]
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            sub_fields, sub_sections = walk(hint, f"{prefix}{f.name}.")
            fields_ += sub_fields
            sections += sub_sections
        elif CHECK in f.metadata:
            md = f.metadata
            optional = type(None) in typing.get_args(hint)
            fields_.append(
                Declared(
                    f"{prefix}{f.name}",
                    md[CHECK],
                    optional,
                    md["each"],
                    md["value"],
                    md["after"],
                    md["gene"],
                )
            )
    return fields_, sections


def ordered(declared: list[Declared]) -> tuple[Declared, ...]:
    """Declaration order, except that a field comes after every field its bounds refer to."""
    by_path = {d.path: d for d in declared}
    for d in declared:
        unknown = [p for p in d.deps if p not in by_path]
        if unknown:
            raise AssertionError(f"{d.path}: its declaration refers to unknown fields {unknown}")
    depth: dict[str, int] = {}

    def depth_of(path: str, seen: tuple = ()) -> int:
        if path in seen:
            raise AssertionError(f"circular field references: {' -> '.join(seen + (path,))}")
        if path not in depth:
            deps = by_path[path].deps
            depth[path] = 1 + max(depth_of(p, seen + (path,)) for p in deps) if deps else 0
        return depth[path]

    order = {d.path: i for i, d in enumerate(declared)}
    return tuple(sorted(declared, key=lambda d: (depth_of(d.path), order[d.path])))


def check_declared(d: Declared, value: Any, cfg) -> None:
    if value is None and d.optional:
        return
    if d.each:
        for i, v in enumerate(value):
            d.spec.check(f"{d.path}[{i}]", v, cfg)
    else:
        d.spec.check(d.path, value, cfg)


Used = Mapping[str, Callable[[Any], bool]]  # dotted path of a section or field -> cfg -> read?


def in_use(path: str, cfg, used: Used) -> bool:
    """Whether ``cfg``'s mode reads ``path``: the predicate of the longest entry of ``used`` that
    is ``path`` or a section holding it decides (True where none is)."""
    holders = [p for p in used if path == p or path.startswith(p + ".")]
    return not holders or bool(used[max(holders, key=len)](cfg))


def check_config(cfg, checks: tuple[Declared, ...], sections: list, used: Used) -> None:
    """Check the declared fields (in ``checks`` order), then the rules of each section, of a
    config; raise ConfigError naming the first invalid field. Fields and sections that ``cfg``'s
    mode does not read (``used``) are skipped, and so are those absent from ``cfg`` (e.g. the
    saved config of an older run)."""
    for d in checks:
        value = lookup(cfg, d.path)
        if value is not MISSING and in_use(d.path, cfg, used):
            check_declared(d, value if d.value is None else d.value(cfg), cfg)
    for cls, prefix in sections:
        node = lookup(cfg, prefix[:-1]) if prefix else cfg
        if node is MISSING or (prefix and not in_use(prefix[:-1], cfg, used)):
            continue
        for fn in _RULES.get(cls, ()):
            fn(node, prefix)
