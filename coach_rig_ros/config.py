"""Validated configuration: YAML -> frozen dataclasses, once, at load time.

The dataclass *is* the schema: its fields, their type hints and defaults say which keys exist,
what type they have and which are optional. :func:`build` converts a plain mapping (parsed YAML)
into the dataclass, recursively, and rejects unknown keys, missing keys, wrong types and values
outside ``Literal`` choices with a :class:`ConfigError` that names the file, the dotted key path
and the allowed values. Nothing deep inside the core reads YAML dictionaries.

Supported field types: ``bool``, ``int``, ``float`` (ints accepted), ``str``, ``Literal[...]``,
``X | None``, ``tuple[X, ...]``, ``tuple[X, Y]``, ``dict[str, X]``, nested dataclasses.
A dataclass may define ``validate(self) -> None`` raising ``ValueError`` for cross-field checks;
its message is wrapped with the file and key path.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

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


def load(cls: type[T], path: str | Path, section: str | None = None) -> T:
    """Load ``path`` (optionally its top-level ``section``) into dataclass ``cls``."""
    data = load_yaml(path) if section is None else load_section(path, section)
    return build(cls, data, source=str(path), key=section or "")


def build(cls: type[T], data: Any, source: str = "<config>", key: str = "") -> T:
    """Build dataclass ``cls`` from mapping ``data``; see the module docstring."""
    return typing.cast(T, _convert(cls, data, source, key))


def _where(source: str, key: str) -> str:
    return f"{source}: {key}" if key else f"{source}:"


def _convert(tp: Any, value: Any, source: str, key: str) -> Any:
    origin = get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return _build_dataclass(tp, value, source, key)
    if tp is Any:
        return value
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise ConfigError(f"{_where(source, key)} value {value!r} not allowed; "
                              f"allowed: {', '.join(map(repr, allowed))}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, source, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if len(errors) == 1 else
                          f"{_where(source, key)} {value!r} matches none of {tp}")
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{_where(source, key)} expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, source, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{_where(source, key)} expected {len(args)} values, "
                              f"got {len(value)}")
        return tuple(_convert(a, v, source, f"{key}[{i}]")
                     for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if origin is dict:
        kt, vt = get_args(tp)
        if not isinstance(value, dict):
            raise ConfigError(f"{_where(source, key)} expected a mapping, "
                              f"got {type(value).__name__}")
        return {_convert(kt, k, source, f"{key}.{k}"): _convert(vt, v, source, f"{key}.{k}")
                for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{_where(source, key)} expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{_where(source, key)} expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{_where(source, key)} expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{_where(source, key)} expected a string, got {value!r}")
        return value
    raise ConfigError(f"{_where(source, key)} unsupported field type {tp!r}")


def _build_dataclass(cls: type, value: Any, source: str, key: str) -> Any:
    if value is None:
        value = {}
    if not isinstance(value, dict):
        raise ConfigError(f"{_where(source, key)} expected a mapping, got {type(value).__name__}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = [k for k in value if k not in fields]
    if unknown:
        prefix = f"{key}." if key else ""
        raise ConfigError(f"{source}: unknown key {prefix}{unknown[0]}; "
                          f"allowed keys: {', '.join(sorted(fields))}")
    kwargs = {}
    for name, f in fields.items():
        sub = f"{key}.{name}" if key else name
        if name in value:
            kwargs[name] = _convert(hints[name], value[name], source, sub)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{source}: missing required key {sub}")
    try:
        obj = cls(**kwargs)
        validate = getattr(obj, "validate", None)
        if callable(validate):
            validate()
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{_where(source, key)} {exc}") from None
    return obj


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
