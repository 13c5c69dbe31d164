"""The field types every document model is built from: strict, finite, bounded numbers and the
frozen, extra-forbidding base model."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, Strict

from planner_core.documents.limits import LIMITS

_C = LIMITS.coordinate
# A coordinate or length of the world: strict, finite, bounded.
Coord = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=-_C, le=_C)]
PositiveLength = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=_C)]
Point = tuple[Coord, Coord]
Speed = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=_C)]
Angle = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=-_C, le=_C)]


def to_list(value: Any) -> Any:
    """``value.tolist()`` where it has one: the simulation hands numpy arrays to the result models,
    which need not import numpy for it."""
    tolist = getattr(value, "tolist", None)
    return tolist() if callable(tolist) else value


# Result coordinates are computed by us, not typed in: finite, but not bounded.
Vec2 = tuple[Annotated[float, Field(allow_inf_nan=False)], Annotated[float, Field(allow_inf_nan=False)]]
PointList = Annotated[list[Vec2], BeforeValidator(to_list)]

MODEL_CONFIG = ConfigDict(frozen=True, extra="forbid")


class FrozenModel(BaseModel):
    """The documents' base model: immutable, unknown fields rejected."""

    model_config = MODEL_CONFIG

