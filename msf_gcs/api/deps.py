"""``Annotated`` dependency aliases (FastAPI "bigger applications"): the shared services and scope checks."""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import APIKeyHeader

from msf_gcs.api.problems import ApiProblem
from msf_gcs.api.security import AuthFailure, Principal
from msf_gcs.api.services import Services

__all__ = ["ServicesDep", "get_services", "require"]

_api_key = APIKeyHeader(name="X-API-Key", auto_error=False, description="an API key from `msf-gcs keys create`")


async def get_services(request: Request) -> Services:
    """``async`` on purpose: FastAPI runs a plain ``def`` dependency in its thread pool, a thread hop per request
    (two handoffs between threads, each a wait for a core on a loaded machine) to read one attribute."""
    services: Services = request.app.state.services
    return services


ServicesDep = Annotated[Services, Depends(get_services)]


async def check_access(services: Services, key: str | None, scope: str, caller: str) -> Principal:
    """Authenticate, authorise and rate-limit one call (raises :class:`ApiProblem` 401/403/429)."""
    try:
        principal = await services.keys.authenticate(key, scope)
    except AuthFailure as failure:
        headers = {"WWW-Authenticate": "APIKey"} if failure.status == 401 else {}
        slug = "unauthorized" if failure.status == 401 else "forbidden"
        raise ApiProblem(failure.status, slug, failure.detail, headers=headers) from None
    wait_s = services.limiter.take(principal.key_id or caller)
    if wait_s > 0:
        retry = max(1, int(wait_s + 0.999))
        raise ApiProblem(
            429,
            "rate-limited",
            f"over {services.settings.rate_per_s:g} requests/s for this key",
            headers={"Retry-After": str(retry)},
            retry_after_s=retry,
        )
    return principal


def require(scope: str) -> Callable[..., Awaitable[Principal]]:
    """A dependency that lets the call through only with a key holding ``scope`` (or in open mode)."""

    async def dependency(
        request: Request, services: ServicesDep, key: Annotated[str | None, Depends(_api_key)]
    ) -> Principal:
        caller = request.client.host if request.client else "unknown"
        return await check_access(services, key, scope, caller)

    return dependency


Read = Annotated[Principal, Depends(require("read"))]
Plan = Annotated[Principal, Depends(require("plan"))]
Fly = Annotated[Principal, Depends(require("fly"))]
