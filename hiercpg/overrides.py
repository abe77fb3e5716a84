"""Dotted overrides of config fields, the one path by which every tool changes a task's config:
`sim.solver_iterations=2`, `terrain.courses.platform_columns=4`, `commands.vx_range=[0.5,1.0]`;
a term in a list of named terms by its name: `rewards.terms.feet_stumble.weight=5`.

Each item names a field through nested frozen dataclasses and gives a value, read as JSON (numbers, true,
false, null, lists) or, where that fails, as a plain string; it must fit the field's current value (an int
field takes an int, a float field any number, a tuple a list). The config is never mutated: the result is a
copy with dataclasses.replace along the path.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import Any


def split(items: Sequence[str], sections: Sequence[str]) -> dict[str, list[str]]:
    """Items by the config they address: `train.X` to "train", `env.X` and bare `X` to "env"; a section the
    tool does not have (not in `sections`) is a ValueError."""
    parts: dict[str, list[str]] = {section: [] for section in sections}
    for item in items:
        head, _, rest = item.partition(".")
        section, path = (head, rest) if head in ("env", "train") and rest else ("env", item)
        if section not in parts:
            raise ValueError(f"override '{item}': this tool takes env fields only (train.* applies to train.py)")
        parts[section].append(path)
    return parts


def apply(cfg: Any, items: Sequence[str]) -> Any:
    """cfg with every `path=value` item applied, in order; a ValueError naming the item that does not fit."""
    for item in items:
        path, sep, text = item.partition("=")
        if not sep or not path:
            raise ValueError(f"an override is FIELD=VALUE, e.g. sim.solver_iterations=2 (got '{item}')")
        cfg = _replace(cfg, path.split("."), _parse(text), item)
    return cfg


def _parse(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _replace(node: Any, names: list[str], value: Any, item: str) -> Any:
    name, rest = names[0], names[1:]
    fields = [f.name for f in dataclasses.fields(node)] if dataclasses.is_dataclass(node) else []
    if name not in fields:
        known = f"; {type(node).__name__} has {', '.join(fields)}" if fields else ""
        raise ValueError(f"override '{item}': no config field '{name}'{known}")
    current = getattr(node, name)
    if rest and _is_named_list(current):
        return dataclasses.replace(node, **{name: _replace_named(current, rest, value, item)})
    if rest:
        return dataclasses.replace(node, **{name: _replace(current, rest, value, item)})
    if dataclasses.is_dataclass(current):
        raise ValueError(f"override '{item}': '{name}' is a section; name one of its fields")
    return dataclasses.replace(node, **{name: _fit(current, value, item)})


def _is_named_list(value: Any) -> bool:
    """A tuple of named dataclasses (reward or observation terms): its items are addressed by name."""
    if not isinstance(value, tuple) or not value:
        return False
    return all(dataclasses.is_dataclass(v) and hasattr(v, "name") for v in value)


def _replace_named(items: tuple, names: list[str], value: Any, item: str) -> tuple:
    """items with the one named names[0] changed along names[1:] (`rewards.terms.feet_stumble.weight=5`)."""
    known = [v.name for v in items]
    if names[0] not in known:
        raise ValueError(f"override '{item}': no term '{names[0]}'; the terms are {', '.join(known)}")
    if len(names) == 1:
        raise ValueError(f"override '{item}': '{names[0]}' is a term; name one of its fields")
    return tuple(_replace(v, names[1:], value, item) if v.name == names[0] else v for v in items)


def _fit(current: Any, value: Any, item: str) -> Any:
    """value as the type of the field's current value (None: any value; a callable field cannot be set)."""
    kind = type(current)
    if current is None:
        return tuple(value) if isinstance(value, list) else value
    if isinstance(current, bool) or isinstance(value, bool):
        ok = isinstance(current, bool) and isinstance(value, bool)
    elif isinstance(current, int):
        ok = isinstance(value, int)
    elif isinstance(current, float):
        ok = isinstance(value, int | float)
        value = float(value) if ok else value
    elif isinstance(current, str):
        ok = isinstance(value, str)
    elif isinstance(current, tuple) and value == []:  # any tuple can be emptied, e.g. train.stages=[]
        ok, value = True, ()
    elif isinstance(current, tuple):  # of numbers or strings; a tuple of terms or sections is set in code
        ok = isinstance(value, list) and all(not isinstance(v, dict | list) for v in value)
        ok = ok and not any(dataclasses.is_dataclass(c) or callable(c) for c in current)
        value = tuple(value) if ok else value
    else:
        ok = False
    if not ok:
        raise ValueError(f"override '{item}': the field holds {kind.__name__} ({current!r}), not {value!r}")
    return value
