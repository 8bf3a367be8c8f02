"""Every key of a scenario file as a row: its dotted path, type, default, unit and description, read from
the pydantic models of :mod:`ttbsim.scenario.schema` (``Field(description=...)`` and the unit the
field's name carries, :func:`ttbsim.scenario.schema.unit_of_field`). ``ttbsim schema --table``,
``ttbsim check --explain`` and the documentation's schema page are drawn from these rows.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from ttbsim.scenario.schema import Scenario, unit_of_field


@dataclass(frozen=True)
class FieldRow:
    path: str          # dotted, a vehicle's fields under vehicles.NAME
    kind: str          # the type, "table" for a nested model
    default: str       # as TOML-like text; "from the preset", "required" or "" for a table
    unit: str          # "-" for a number without unit, "" for text and tables
    description: str


def models_in(annotation: object) -> list[type[BaseModel]]:
    """The pydantic models an annotation holds (directly, in a union, a list or a dict's values)."""
    found: list[type[BaseModel]] = []
    stack = [annotation]
    while stack:
        a = stack.pop()
        if isinstance(a, type) and issubclass(a, BaseModel):
            found.append(a)
        stack.extend(typing.get_args(a))
    return list(dict.fromkeys(found))


def type_name(annotation: object) -> str:
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return " | ".join(f'"{a}"' if isinstance(a, str) else str(a) for a in typing.get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a) for a in typing.get_args(annotation))
    if origin is typing.Annotated:
        return type_name(typing.get_args(annotation)[0])
    if origin is not None:
        args = ", ".join(type_name(a) for a in typing.get_args(annotation))
        return f"{getattr(origin, '__name__', str(origin))}[{args}]"
    if annotation is type(None):
        return "none"
    return getattr(annotation, "__name__", str(annotation))


def scenario_fields(model: type[BaseModel] = Scenario, prefix: str = "") -> list[FieldRow]:
    """Every field of ``model`` and of the models below it, in their order."""
    rows: list[FieldRow] = []
    for name, field in model.model_fields.items():
        path = prefix + name
        nested = models_in(field.annotation)
        if nested:
            default = ""
        elif field.default_factory is not None:
            default = repr(field.default_factory()).replace("'", '"')
        elif field.default is PydanticUndefined:
            default = "from the preset" if "preset" in model.model_fields else "required"
        else:
            default = repr(field.default).replace("'", '"')
        kind = "table" if nested else type_name(field.annotation)
        unit = unit_of_field(name) or ("-" if kind in ("float", "int") else "")
        rows.append(FieldRow(path, kind, default, unit, field.description or ""))
        below = path + (".NAME." if typing.get_origin(field.annotation) is dict else ".")
        for sub in nested:
            rows += scenario_fields(sub, below)
    return rows


def generic_path(path: str) -> str:
    """A resolved scenario's dotted path as the field table names it (``vehicles.ICE3-motor.length_m``
    -> ``vehicles.NAME.length_m``)."""
    parts = path.split(".")
    if parts[0] == "vehicles" and len(parts) > 2:
        parts[1] = "NAME"
    return ".".join(parts)


def flatten(data: dict, prefix: str = "") -> list[tuple[str, object]]:
    """A nested dict's leaves as (dotted path, value), in order."""
    out: list[tuple[str, object]] = []
    for key, value in data.items():
        if isinstance(value, dict) and value:
            out += flatten(value, f"{prefix}{key}.")
        else:
            out.append((f"{prefix}{key}", value))
    return out
