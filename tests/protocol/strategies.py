"""Hypothesis strategies for any wire model, built from its fields and their constraints.

Written here because no maintained library generates pydantic v2 models with their
constraints (patterns, bounds, lengths, discriminated unions) honoured.
"""

from __future__ import annotations

import enum
import math
import types
import typing
from typing import Any, Literal, Union

import annotated_types
from hypothesis import strategies as st
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

MAX_LIST = 3


def _constraints(metadata: list[Any]) -> dict[str, Any]:
    found: dict[str, Any] = {}
    for item in metadata:
        items = item.metadata if isinstance(item, FieldInfo) else [item]
        for m in items:
            for name in ("ge", "gt", "le", "lt", "min_length", "max_length", "pattern"):
                value = getattr(m, name, None)
                if value is not None:
                    found[name] = value
            if isinstance(m, annotated_types.MinLen):
                found["min_length"] = m.min_length
            if isinstance(m, annotated_types.MaxLen):
                found["max_length"] = m.max_length
    return found


def _unwrap(annotation: Any, metadata: list[Any]) -> tuple[Any, list[Any]]:
    while typing.get_origin(annotation) is typing.Annotated:
        args = typing.get_args(annotation)
        annotation, metadata = args[0], [*metadata, *args[1:]]
    return annotation, metadata


def for_annotation(annotation: Any, metadata: list[Any] | None = None) -> st.SearchStrategy:
    annotation, metadata = _unwrap(annotation, list(metadata or []))
    c = _constraints(metadata)
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return st.sampled_from(typing.get_args(annotation))
    if origin in (Union, types.UnionType):
        return st.one_of([for_annotation(arg) for arg in typing.get_args(annotation)])
    if origin is list:
        (item,) = typing.get_args(annotation)
        return st.lists(
            for_annotation(item),
            min_size=c.get("min_length", 0),
            max_size=min(c.get("max_length", MAX_LIST), max(MAX_LIST, c.get("min_length", 0))),
        )
    if origin is tuple:
        return st.tuples(*[for_annotation(arg) for arg in typing.get_args(annotation)])
    if annotation is type(None):
        return st.none()
    if annotation is bool:
        return st.booleans()
    if annotation is int:
        low = c.get("ge", c["gt"] + 1 if "gt" in c else -(2**40))
        high = c.get("le", c["lt"] - 1 if "lt" in c else 2**40)
        return st.integers(low, high)
    if annotation is float:
        low = c.get("ge", c.get("gt", -1e6))
        high = c.get("le", c.get("lt", 1e6))
        return st.floats(
            low, high, allow_nan=False, allow_infinity=False, exclude_min="gt" in c, exclude_max="lt" in c
        ).filter(math.isfinite)
    if annotation is str:
        if "pattern" in c:
            return st.from_regex(c["pattern"], fullmatch=True).filter(lambda s: len(s) <= c.get("max_length", 10**6))
        return st.text(max_size=min(c.get("max_length", 20), 20))
    if annotation is bytes:
        return st.binary(max_size=64)
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return st.sampled_from(list(annotation))
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return for_model(annotation)
    raise NotImplementedError(f"no strategy for {annotation!r}")


def _build(model: type[BaseModel], values: dict[str, Any]) -> BaseModel | None:
    try:
        return model(**values)
    except ValidationError:
        return None  # cross-field validators (e.g. one position per joint) reject some draws


def _unit(size: int) -> st.SearchStrategy:
    """Unit vectors of ``size`` components (directions, quaternions): drawn, then normalized."""
    component = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
    vectors = st.lists(component, min_size=size, max_size=size).filter(lambda v: math.fsum(c * c for c in v) > 1e-6)
    return vectors.map(lambda v: [c / math.sqrt(math.fsum(x * x for x in v)) for c in v])


def _special(model: type[BaseModel]) -> st.SearchStrategy | None:
    """Models whose fields constrain each other more than a filter can find by chance."""
    from protocol.messages import Rotation3D, UnitVector3D

    if model is UnitVector3D:
        return _unit(3).map(lambda v: UnitVector3D(x=v[0], y=v[1], z=v[2]))
    if model is Rotation3D:
        return _unit(4).map(lambda v: Rotation3D(x=v[0], y=v[1], z=v[2], w=v[3]))
    return None


def for_model(model: type[BaseModel]) -> st.SearchStrategy:
    special = _special(model)
    if special is not None:
        return special
    fields = {name: for_annotation(field.annotation, field.metadata) for name, field in model.model_fields.items()}
    return st.fixed_dictionaries(fields).map(lambda values: _build(model, values)).filter(lambda m: m is not None)
