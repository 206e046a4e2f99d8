"""schemathesis hooks (``SCHEMATHESIS_HOOKS``): the service's own server-error check."""

from __future__ import annotations

from typing import Any

import schemathesis


@schemathesis.check
def no_unexpected_server_error(ctx: Any, response: Any, case: Any) -> bool | None:
    """No 5xx; errors are problem+json, no traceback."""
    status = response.status_code
    if status >= 500:
        raise AssertionError(f"server error {status}: {response.text[:200]}")
    if status >= 400:
        media = response.headers.get("content-type", [""])
        media = media[0] if isinstance(media, list) else media
        if media != "application/problem+json" or "Traceback" in response.text:
            raise AssertionError(f"{status} answered as {media!r}")
    return None
