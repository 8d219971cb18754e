"""Validated configuration: YAML -> frozen dataclasses, once, at load time.

The dataclass *is* the schema: its fields, their type hints and defaults say which keys exist,
what type they have and which are optional. :func:`build` converts a plain mapping (parsed YAML)
into the dataclass, recursively, and rejects unknown keys, missing keys, wrong types, non-finite
numbers and values outside ``Literal`` choices with an error (:class:`ConfigError` unless the
caller names its own) that names the file, the dotted key path and the allowed values.
:func:`to_dict` is its inverse. Nothing deep inside the core reads YAML dictionaries.

Supported field types: ``bool``, ``int``, ``float`` (ints accepted, finite), ``str``,
``Literal[...]``, ``X | None``, ``X | Y`` (the first arm that accepts the value), ``tuple[X, ...]``,
``tuple[X, Y]``, ``dict[str, X]``, nested dataclasses, and *tagged unions*: a union of
dataclasses that each declare ``type: Literal["<tag>"]`` is resolved by the mapping's ``type``
key (``{type: bump, height: 0.05, ...}`` builds the ``Bump`` arm), and an unknown tag is an error
naming the allowed ones.

Cross-field checks live in one place, :meth:`ConfigModel.validate`, which a config dataclass
inherits from :class:`ConfigModel`; it runs once, when the object is made (by :func:`build` or
directly), and :func:`build` adds the file and key path to its message.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import types
import typing
from pathlib import Path
from typing import Any, ClassVar, Literal, Self, TypeVar, get_args, get_origin, get_type_hints

import yaml

from coach_rig_ros.errors import CoachRigError

T = TypeVar("T")


class ConfigError(CoachRigError):
    """Invalid configuration file or value; the message names file and key."""


_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's safe loader where PyYAML was built with it (the same documents, ~10x faster)."""


@functools.lru_cache(maxsize=64)
def _parse(text: str) -> Any:
    return yaml.load(text, Loader=_LOADER)  # a safe loader (no object tags)


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file; errors name the file (and line for syntax errors).

    Parses are memoised by the file's text (a changed file is parsed again) and every call
    gets its own deep copy: a proving-ground run reads five config files, and parsing them
    was a fifth of a short diagnosis run."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read config file ({exc.strerror or exc})") from None
    try:
        return copy.deepcopy(_parse(text))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{p}:{where} invalid YAML: {getattr(exc, 'problem', exc)}") from None


def load_section(path: str | Path, section: str) -> dict[str, Any]:
    """The mapping under top-level key ``section`` of a YAML file. The file may hold only that
    key (and ``schema_version``); anything else is rejected naming the key."""
    data = load_yaml(path)
    if not isinstance(data, dict) or section not in data:
        raise ConfigError(f"{path}: missing top-level key {section!r}")
    unknown = [k for k in data if k not in (section, "schema_version")]
    if unknown:
        raise ConfigError(f"{path}: unknown key {unknown[0]}; allowed keys: {section}, "
                          "schema_version")
    body = data[section]
    if body is None:
        return {}
    if not isinstance(body, dict):
        raise ConfigError(f"{path}: {section} expected a mapping, got {type(body).__name__}")
    return body


class ConfigModel:
    """Mixin of a config dataclass: its checks, its reader and its writer, in one place.

    * :meth:`validate` (override it; raise ``ValueError`` naming the field) runs once, when the
      object is made -- by :func:`build` or directly -- from ``__post_init__``, which re-raises
      the message as the class's ``invalid`` error, prefixed by ``invalid_prefix``. A subclass
      that needs its own ``__post_init__`` (normalising a field) calls
      ``super().__post_init__()`` at its end.
    * :meth:`from_dict` is :func:`build` under the key path ``config_key``, raising
      ``read_error`` (default :class:`ConfigError`) -- also when the class is read as a
      section of another config (a bad key under ``conditioning`` of a correlation config is a
      ``ConditioningError``); :meth:`to_dict` is :func:`to_dict`.
    """

    invalid: ClassVar[type[Exception]] = ConfigError
    invalid_prefix: ClassVar[str] = ""
    read_error: ClassVar[type[Exception]] = ConfigError
    config_key: ClassVar[str] = ""

    def validate(self) -> None:
        """Cross-field checks (none by default); raise ``ValueError`` naming the field."""

    def __post_init__(self) -> None:
        try:
            self.validate()
        except ValueError as exc:
            if isinstance(exc, self.invalid):
                raise
            raise self.invalid(f"{self.invalid_prefix}{exc}") from None

    @classmethod
    def from_dict(cls, data: Any, source: str = "<config>", key: str | None = None) -> Self:
        """Build from a plain mapping (parsed YAML / JSON) with :func:`build`; errors name
        ``source`` and the key path below ``key`` (default ``config_key``)."""
        return build(cls, data, source, cls.config_key if key is None else key,
                     error=cls.read_error)

    def to_dict(self) -> dict[str, Any]:
        """The plain mapping :meth:`from_dict` reads back to an equal object."""
        return typing.cast(dict[str, Any], to_dict(self))


def load(cls: type[T], path: str | Path, section: str | None = None,
         error: type[Exception] = ConfigError) -> T:
    """Load ``path`` (optionally its top-level ``section``) into dataclass ``cls``."""
    data = load_yaml(path) if section is None else load_section(path, section)
    return build(cls, data, source=str(path), key=section or "", error=error)


def build(cls: type[T], data: Any, source: str = "<config>", key: str = "",
          error: type[Exception] = ConfigError) -> T:
    """Build dataclass ``cls`` from mapping ``data``; see the module docstring. Every problem
    raises ``error`` (a ``CoachRigError`` subclass taking one message) naming ``source`` and the
    dotted key path below ``key``."""
    return typing.cast(T, _Builder(source, error).convert(cls, data, key))


def to_dict(obj: Any) -> Any:
    """The plain (YAML/JSON) form of a config dataclass: nested dataclasses become mappings of
    their init fields, tuples lists; ``build(type(obj), to_dict(obj)) == obj``."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name))
                for f in dataclasses.fields(obj) if f.init}
    if isinstance(obj, tuple | list):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def _where(source: str, key: str) -> str:
    return f"{source}: {key}" if key else f"{source}:"


def _kind(tp: Any) -> str:
    """What a YAML value of type (or field type) ``tp`` is written as."""
    origin = get_origin(tp) or tp
    if (dataclasses.is_dataclass(tp) and isinstance(tp, type)) or origin is dict:
        return "mapping"
    return "list" if origin in (tuple, list) else "scalar"


def _tagged_arms(arms: tuple[Any, ...]) -> dict[Any, type] | None:
    """``{tag: arm}`` when every arm is a dataclass declaring ``type: Literal[tag]``, else None."""
    tags: dict[Any, type] = {}
    for arm in arms:
        if not (dataclasses.is_dataclass(arm) and isinstance(arm, type)):
            return None
        hint = get_type_hints(arm).get("type")
        if get_origin(hint) is not Literal or len(get_args(hint)) != 1:
            return None
        tags[get_args(hint)[0]] = arm
    return tags


@dataclasses.dataclass(frozen=True)
class _Builder:
    """One :func:`build` call: where the data came from and which error to raise."""

    source: str
    error: type[Exception]

    def fail(self, key: str, message: str) -> Exception:
        return self.error(f"{_where(self.source, key)} {message}")

    def convert(self, tp: Any, value: Any, key: str) -> Any:
        origin = get_origin(tp)
        if dataclasses.is_dataclass(tp) and isinstance(tp, type):
            return self.dataclass(tp, value, key)
        if tp is Any:
            return value
        if origin is Literal:
            allowed = get_args(tp)
            if value not in allowed:
                raise self.fail(key, f"value {value!r} not allowed; "
                                     f"allowed: {', '.join(map(repr, allowed))}")
            return value
        if origin in (typing.Union, types.UnionType):
            return self.union(tp, value, key)
        if origin is tuple:
            return self.sequence(get_args(tp), value, key)
        if origin is dict:
            kt, vt = get_args(tp)
            if not isinstance(value, dict):
                raise self.fail(key, f"expected a mapping, got {type(value).__name__}")
            return {self.convert(kt, k, f"{key}.{k}"): self.convert(vt, v, f"{key}.{k}")
                    for k, v in value.items()}
        return self.scalar(tp, value, key)

    def union(self, tp: Any, value: Any, key: str) -> Any:
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        arms = tuple(a for a in args if a is not type(None))
        tagged = _tagged_arms(arms)
        if tagged is not None:
            tag = value.get("type") if isinstance(value, dict) else None
            if tag not in tagged:
                raise self.error(f"{self.source}: {key}.type must be one of "
                                 f"{', '.join(map(str, tagged))}; got {tag!r}")
            return self.convert(tagged[tag], value, key)
        errors = []
        for arm in arms:
            try:
                return self.convert(arm, value, key)
            except self.error as exc:
                errors.append((arm, str(exc)))
        # the arm of the value's own kind (a mapping for a dataclass) says what is wrong
        own = [msg for arm, msg in errors if _kind(arm) == _kind(type(value))]
        if len(own) == 1 or len(errors) == 1:
            raise self.error(own[0] if own else errors[0][1])
        raise self.fail(key, f"{value!r} matches none of "
                             f"{' | '.join(getattr(a, '__name__', str(a)) for a in arms)}")

    def sequence(self, args: tuple[Any, ...], value: Any, key: str) -> tuple[Any, ...]:
        if not isinstance(value, list | tuple):
            raise self.fail(key, f"expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(self.convert(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise self.fail(key, f"expected {len(args)} values, got {len(value)}")
        return tuple(self.convert(a, v, f"{key}[{i}]")
                     for i, (a, v) in enumerate(zip(args, value, strict=True)))

    def scalar(self, tp: Any, value: Any, key: str) -> Any:
        if tp is bool:
            if not isinstance(value, bool):
                raise self.fail(key, f"expected true/false, got {value!r}")
            return value
        if tp is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.fail(key, f"expected an integer, got {value!r}")
            return value
        if tp is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self.fail(key, f"expected a number, got {value!r}")
            if not math.isfinite(value):
                raise self.fail(key, f"must be finite, got {value!r}")
            return float(value)
        if tp is str:
            if not isinstance(value, str):
                raise self.fail(key, f"expected a string, got {value!r}")
            return value
        raise self.fail(key, f"unsupported field type {tp!r}")

    def dataclass(self, cls: type, value: Any, key: str) -> Any:
        own = getattr(cls, "read_error", ConfigError)
        if own is not ConfigError and own is not self.error:  # a section with its own error
            return _Builder(self.source, own).dataclass(cls, value, key)
        if value is None:
            value = {}
        if not isinstance(value, dict):
            raise self.fail(key, f"expected a mapping, got {type(value).__name__}")
        hints = get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
        unknown = [k for k in value if k not in fields]
        if unknown:
            prefix = f"{key}." if key else ""
            raise self.error(f"{self.source}: unknown key {prefix}{unknown[0]}; "
                             f"allowed keys: {', '.join(sorted(fields))}")
        kwargs = {}
        for name, f in fields.items():
            sub = f"{key}.{name}" if key else name
            if name in value:
                kwargs[name] = self.convert(hints[name], value[name], sub)
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise self.error(f"{self.source}: missing required key {sub}")
        try:
            return cls(**kwargs)  # a ConfigModel class checks itself here, once
        except (ValueError, TypeError, CoachRigError) as exc:
            raise self.fail(key, str(exc)) from None


def schema_of(cls: type, prefix: str = "") -> list[tuple[str, str, str]]:
    """Flat list of ``(key, type, default)`` rows documenting a config dataclass."""
    rows: list[tuple[str, str, str]] = []
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(tp):
            rows.extend(schema_of(tp, name + "."))  # type: ignore[arg-type]
            continue
        if f.default is not dataclasses.MISSING:
            default = repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = repr(f.default_factory())
        else:
            default = "(required)"
        rows.append((name, str(tp).replace("typing.", ""), default))
    return rows
