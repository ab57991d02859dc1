"""Typed configuration files: YAML -> frozen dataclasses, unknown keys are errors.

Configs live under configs/ (the ones a user runs at the top, the shipped chain in shipped/, ablations
and history in their folders) and are found by name; a file may name a `base:` config whose values
it overrides.
Imports nothing from the project beyond the dataclasses it is given.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"
T = TypeVar("T")


def config_files() -> dict[str, Path]:
    """Every configuration under configs/ (its sub-folders included) by name; names are unique."""
    found: dict[str, Path] = {}
    for path in sorted(CONFIG_DIR.rglob("*.yaml")):
        if path.stem in found:
            raise ValueError(f"two configs are named {path.stem!r}: {found[path.stem]} and {path}; "
                             "rename one")
        found[path.stem] = path
    return found


def resolve_config_path(name_or_path: str | Path) -> Path:
    """A YAML path, or a config name found anywhere under configs/ (`ae_cpu`, `ct_cpu_v7_ae6`)."""
    p = Path(name_or_path)
    if p.exists():
        return p
    known = config_files()
    stem = p.stem if p.suffix in (".yaml", ".yml") else p.name
    if stem in known:
        return known[stem]
    raise FileNotFoundError(
        f"config {str(name_or_path)!r} not found: give a YAML path or one of the names under {CONFIG_DIR} "
        f"({', '.join(sorted(known))})"
    )


def read_yaml(path: Path) -> dict[str, Any]:
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: top level must be a mapping")
    base = data.pop("base", None)
    if base:
        merged = read_yaml(resolve_config_path(path.parent / base if not Path(base).is_absolute() else base))
        for k, v in data.items():
            merged[k] = {**merged[k], **v} if isinstance(v, dict) and isinstance(merged.get(k), dict) else v
        return merged
    return data


def build(cls: type[T], values: dict[str, Any], where: str = "") -> T:
    """Instantiate a (nested) frozen dataclass, rejecting unknown keys with a helpful message."""
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = set(values) - set(fields)
    if unknown:
        raise ValueError(f"{where or cls.__name__}: unknown config key(s) {sorted(unknown)}; "
                         f"allowed: {sorted(fields)}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, v in values.items():
        tp = hints[name]
        if dataclasses.is_dataclass(tp) and isinstance(v, dict):
            v = build(tp, v, f"{where}.{name}" if where else name)
        elif tp in (int, float, str, bool) and not isinstance(v, tp):
            if tp is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            else:
                raise ValueError(f"{where or cls.__name__}.{name}: expected {tp.__name__}, got {v!r}")
        elif typing.get_origin(tp) in (tuple,) and isinstance(v, list):
            v = tuple(v)
        elif isinstance(tp, types.UnionType) and isinstance(v, list):
            v = tuple(v)
        kwargs[name] = v
    return cls(**kwargs)


def config_from_args(cls: type[T], args: Any, **values: Any) -> T:
    """A command's config dataclass from its parsed arguments: every field whose name is an argparse
    destination is taken from `args` (a list as a tuple), `values` give the others (or override);
    missing ones keep the dataclass default."""
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    taken = {k: tuple(v) if isinstance(v, list) else v for k, v in vars(args).items()
             if k in names and k not in values}
    return cls(**taken, **values)


def add_config_arguments(parser: Any, cls: type, helps: dict[str, str] | None = None,
                         skip: tuple[str, ...] = ()) -> None:
    """One `--field-name` option per field of a config dataclass (but `skip`), typed and defaulted by
    the field: a tuple takes one or more values, a bool defaulting to False is a switch, `X | None`
    is an X defaulting to None; `helps`: the options' help by field name."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not f.init or f.name in skip:
            continue
        tp, default = hints[f.name], None if f.default is dataclasses.MISSING else f.default
        opts: dict[str, Any] = {"help": (helps or {}).get(f.name)}
        if tp is bool:
            opts["action"] = "store_true"
        elif typing.get_origin(tp) is tuple:
            opts |= {"type": typing.get_args(tp)[0], "nargs": "+", "default": list(default or ())}
        else:
            if isinstance(tp, types.UnionType):
                tp = next(a for a in typing.get_args(tp) if a is not type(None))
            opts |= {"type": tp, "default": default}
        parser.add_argument("--" + f.name.replace("_", "-"), **opts)


def load_config(cls: type[T], name_or_path: str | Path, overrides: dict[str, Any] | None = None) -> T:
    path = resolve_config_path(name_or_path)
    values = read_yaml(path)
    for dotted, v in (overrides or {}).items():
        node = values
        *parents, leaf = dotted.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = v
    return build(cls, values, path.stem)


def to_dict(cfg: Any) -> dict[str, Any]:
    return dataclasses.asdict(cfg)


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """`key=value` strings from the command line, values parsed as YAML scalars."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"override {item!r} must look like key=value (e.g. train.max_steps=100)")
        k, v = item.split("=", 1)
        out[k] = yaml.safe_load(v)
    return out


def run_mapping(item: str) -> tuple[str, Path]:
    """'NAME=DIR' (a run and its folder, as the bench commands take them) -> (NAME, DIR)."""
    name, sep, path = item.partition("=")
    if not sep or not name or not path:
        raise ValueError(f"wants NAME=DIR (e.g. ct_cpu=runs/ct_cpu_v4_student), got {item!r}")
    return name, Path(path)
