"""Optional bearer token on ``/v1`` (``PATHCHASE_API_TOKEN``), compared in constant time.

An ``async`` dependency on purpose: FastAPI runs plain ``def`` dependencies in the thread pool,
which costs more than the whole ``GET /v1/jobs/{id}``."""

from __future__ import annotations

import hmac

from fastapi import Depends
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from service.errors import ApiError
from service.settings import Settings, get_settings

bearer = HTTPBearer(auto_error=False, description="Required when the server sets PATHCHASE_API_TOKEN.")


async def require_token(
    credentials: HTTPAuthorizationCredentials | None = Depends(bearer),
    settings: Settings = Depends(get_settings),
) -> None:
    if settings.api_token is None:
        return
    expected = settings.api_token.get_secret_value().encode()
    given = (credentials.credentials if credentials is not None and credentials.scheme.lower() == "bearer" else "").encode()
    if not hmac.compare_digest(given, expected):
        raise ApiError(401, "missing or wrong bearer token", headers={"WWW-Authenticate": "Bearer"})
