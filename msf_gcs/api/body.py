"""Reading a JSON body that the edge middleware already parsed, and turning validation failures into 422s with
JSON pointers."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any, TypeVar

from fastapi import Request
from pydantic import BaseModel, ValidationError

from msf_gcs.api.problems import ApiProblem, pointer

__all__ = ["field_pointer", "json_body", "model_from", "openapi_body"]

M = TypeVar("M", bound=BaseModel)
_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def field_pointer(field_path: str, prefix: Sequence[str | int] = ()) -> str:
    """``obstacles[3].radius`` -> ``/obstacles/3/radius`` (the path ``load_scenario`` names in its ValueError);
    the whole document (``scenario``) is the prefix itself."""
    parts: list[str | int] = list(prefix)
    if field_path != "scenario":
        for name, index in _TOKEN.findall(field_path):
            parts.append(int(index) if index else name)
    return pointer(parts)


def json_body(request: Request) -> Any:
    """The parsed body (422 when there is none)."""
    state = request.scope.get("state", {})
    if "json_body" not in state:
        raise ApiProblem(
            422, "validation", "/: a JSON body is required", errors=[{"pointer": "", "detail": "required"}]
        )
    return state["json_body"]


def model_from(model: type[M], data: Any, prefix: Sequence[str | int] = ()) -> M:
    """Validate ``data`` with ``model``; a failure is a 422 listing each error's pointer."""
    try:
        return model.model_validate(data)
    except ValidationError as error:
        errors = [
            {"pointer": pointer([*prefix, *(p for p in e["loc"] if isinstance(p, str | int))]), "detail": e["msg"]}
            for e in error.errors()
        ]
        first = errors[0]
        raise ApiProblem(422, "validation", f"{first['pointer'] or '/'}: {first['detail']}", errors=errors) from None


def openapi_body(model: type[BaseModel], *, required: bool = True) -> dict[str, Any]:
    """``openapi_extra`` for a route that reads its body itself: the model's schema as the request body."""
    return {
        "requestBody": {
            "required": required,
            "content": {"application/json": {"schema": {"$ref": f"#/components/schemas/{model.__name__}"}}},
        }
    }
