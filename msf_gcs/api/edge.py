"""The JSON edge, as pure ASGI middleware in front of every route.

For a request with a body it enforces the size limit (413, from ``Content-Length`` or while reading), the media
type (415 unless ``application/json`` or ``*+json``), well-formed JSON (400) and finite numbers: ``NaN``,
``Infinity`` and overflowing literals such as ``1e999`` answer 422 with the JSON pointer of the first one. The parsed
document is left in ``request.state.json_body`` so routes that validate with ``planners.load_scenario`` do not parse
twice; the body is replayed unchanged for FastAPI's own parsing.
"""

from __future__ import annotations

import json

from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from msf_gcs.api.problems import pointer, problem_response
from planners.scenario import NonFinite, find_non_finite

__all__ = ["JsonEdge"]

_BODY_METHODS = {"POST", "PUT", "PATCH", "DELETE"}


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/") and media.endswith("+json"))


class JsonEdge:
    def __init__(self, app: ASGIApp, *, max_body_bytes: int) -> None:
        self.app = app
        self.max_body_bytes = max_body_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in _BODY_METHODS:
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        path = scope["path"]
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > self.max_body_bytes):
            await self._reject(scope, receive, send, 413, "body-too-large", f"the limit is {self.max_body_bytes} bytes")
            return
        body, more = bytearray(), True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            body.extend(message.get("body", b""))
            more = bool(message.get("more_body", False))
            if len(body) > self.max_body_bytes:
                await self._reject(
                    scope, receive, send, 413, "body-too-large", f"the limit is {self.max_body_bytes} bytes"
                )
                return
        if body:
            if not _is_json(headers.get("content-type", "")):
                detail = f"send application/json, got {headers.get('content-type') or 'no content type'}"
                await self._reject(scope, receive, send, 415, "unsupported-media-type", detail)
                return
            try:
                parsed = json.loads(bytes(body).decode("utf-8"), parse_constant=NonFinite)
            except (UnicodeDecodeError, json.JSONDecodeError, RecursionError, ValueError) as error:
                where = (
                    f" at line {error.lineno} column {error.colno}" if isinstance(error, json.JSONDecodeError) else ""
                )
                await self._reject(scope, receive, send, 400, "malformed-json", f"the body is not JSON{where}")
                return
            bad = find_non_finite(parsed)
            if bad is not None:
                at, token = bad
                detail = f"{pointer(at) or '/'}: {token} is not a finite number"
                response = problem_response(
                    422,
                    "non-finite-number",
                    detail,
                    instance=path,
                    extensions={"errors": [{"pointer": pointer(at), "detail": f"{token} is not a finite number"}]},
                )
                await response(scope, receive, send)
                return
            scope.setdefault("state", {})["json_body"] = parsed
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": bytes(body), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    @staticmethod
    async def _reject(scope: Scope, receive: Receive, send: Send, status: int, slug: str, detail: str) -> None:
        await problem_response(status, slug, detail, instance=scope["path"])(scope, receive, send)
