"""RFC 9457 problem details: every error the API answers is ``application/problem+json``.

``type`` is ``/problems/<slug>``; extensions carry what a client acts on (``errors`` with JSON pointers for
validation, ``plan_id``, ``mav_result``, ``retry_after_s``). Domain failures are mapped here, in one place; an
unexpected exception answers 500 with a correlation id only (never a traceback).
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict
from starlette.exceptions import HTTPException as StarletteHTTPException

__all__ = [
    "PROBLEM_TYPE",
    "ApiProblem",
    "Problem",
    "install_problem_handlers",
    "pointer",
    "problem_answer",
    "problem_response",
    "problem_responses",
]

_log = logging.getLogger(__name__)

PROBLEM_TYPE = "application/problem+json"

_TITLES = {
    400: "Bad request",
    401: "Unauthorized",
    403: "Forbidden",
    404: "Not found",
    405: "Method not allowed",
    406: "Not acceptable",
    409: "Conflict",
    413: "Request body too large",
    415: "Unsupported media type",
    422: "Unprocessable content",
    429: "Too many requests",
    500: "Internal server error",
    501: "Not implemented",
    503: "Service unavailable",
    504: "Gateway timeout",
}


class Problem(BaseModel):
    """The RFC 9457 members plus our extensions (documented per route)."""

    model_config = ConfigDict(extra="allow")

    type: str
    title: str
    status: int
    detail: str | None = None
    instance: str | None = None


class ApiProblem(Exception):  # noqa: N818 - an answer, not a bug
    """Raise anywhere in a request to answer a problem (``extensions`` become top-level members)."""

    def __init__(
        self,
        status: int,
        slug: str,
        detail: str | None = None,
        *,
        title: str | None = None,
        headers: Mapping[str, str] | None = None,
        **extensions: Any,
    ) -> None:
        super().__init__(detail or slug)
        self.status = status
        self.slug = slug
        self.detail = detail
        self.title = title or _TITLES.get(status, "Error")
        self.headers = dict(headers or {})
        self.extensions = extensions


def pointer(path: Sequence[str | int]) -> str:
    """The RFC 6901 JSON pointer of a path (``("obstacles", 3, "radius")`` -> ``/obstacles/3/radius``)."""
    return "".join("/" + str(p).replace("~", "~0").replace("/", "~1") for p in path)


def problem_response(
    status: int,
    slug: str,
    detail: str | None = None,
    *,
    title: str | None = None,
    instance: str | None = None,
    headers: Mapping[str, str] | None = None,
    extensions: Mapping[str, Any] | None = None,
) -> JSONResponse:
    body: dict[str, Any] = {
        "type": f"/problems/{slug}",
        "title": title or _TITLES.get(status, "Error"),
        "status": status,
    }
    if detail is not None:
        body["detail"] = detail
    if instance is not None:
        body["instance"] = instance
    body.update(extensions or {})
    return JSONResponse(body, status_code=status, headers=dict(headers or {}), media_type=PROBLEM_TYPE)


def problem_answer(problem: ApiProblem, instance: str) -> JSONResponse:
    """The answer to a raised :class:`ApiProblem` on the request for ``instance`` (its path)."""
    return problem_response(
        problem.status,
        problem.slug,
        problem.detail,
        title=problem.title,
        instance=instance,
        headers=problem.headers,
        extensions=problem.extensions,
    )


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` entries documenting problem answers for OpenAPI."""
    return {
        s: {"model": Problem, "description": _TITLES.get(s, "Error"), "content": {PROBLEM_TYPE: {}}} for s in statuses
    }


def _validation_errors(error: RequestValidationError) -> list[dict[str, str]]:
    found = []
    for item in error.errors():
        loc = [p for p in item.get("loc", ()) if isinstance(p, str | int)]
        where, rest = (str(loc[0]), loc[1:]) if loc else ("body", [])
        entry = {"detail": str(item.get("msg", "invalid"))}
        if where == "body":
            entry["pointer"] = pointer(rest)
        else:
            entry["parameter"] = ".".join(str(p) for p in rest) or where
            entry["in"] = where
        found.append(entry)
    return found


def _allowed_methods(request: Request) -> list[str]:
    """Every method some route offers on this path (Starlette names only the first matching route's)."""
    from starlette.routing import Match

    methods: set[str] = set()
    for route in request.app.router.routes:
        match, _ = route.matches({**request.scope, "method": "GET"})
        route_methods = getattr(route, "methods", None)
        if match != Match.NONE and route_methods:
            methods |= set(route_methods)
    return sorted(methods)


def install_problem_handlers(app: FastAPI) -> None:
    """Route every error through :func:`problem_response`."""

    async def on_problem(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, ApiProblem)
        return problem_answer(exc, request.url.path)

    async def on_http(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, StarletteHTTPException)
        slug = {404: "not-found", 405: "method-not-allowed"}.get(exc.status_code, f"http-{exc.status_code}")
        detail = exc.detail if isinstance(exc.detail, str) else None
        headers = dict(getattr(exc, "headers", None) or {})
        if exc.status_code == 405:
            headers["Allow"] = ", ".join(_allowed_methods(request))
        return problem_response(exc.status_code, slug, detail, instance=request.url.path, headers=headers)

    async def on_validation(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, RequestValidationError)
        errors = _validation_errors(exc)
        first = errors[0] if errors else {"detail": "invalid request"}
        where = first.get("pointer", first.get("parameter", ""))
        return problem_response(
            422,
            "validation",
            f"{where or '/'}: {first['detail']}",
            instance=request.url.path,
            extensions={"errors": errors},
        )

    async def on_crash(request: Request, exc: Exception) -> JSONResponse:
        correlation = uuid.uuid4().hex
        _log.error("unhandled error %s on %s %s", correlation, request.method, request.url.path, exc_info=exc)
        return problem_response(
            500,
            "internal",
            "an internal error was logged",
            instance=request.url.path,
            extensions={"correlation_id": correlation},
        )

    app.add_exception_handler(ApiProblem, on_problem)
    app.add_exception_handler(StarletteHTTPException, on_http)
    app.add_exception_handler(RequestValidationError, on_validation)
    app.add_exception_handler(Exception, on_crash)
