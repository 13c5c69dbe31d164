"""The viewer: ``GET /`` is a single page (``service/static/index.html``) whose ES modules,
stylesheet and icon are served under ``/viewer/``.

The page talks to the service only through the public REST API and SSE (``/v1/...``), with
relative URLs, so it also works behind a reverse proxy that maps a path prefix to the service.
It fetches nothing from anywhere else: the Content-Security-Policy sent with every file allows
only this origin (no CDN, no external font, no inline script).

The files ship inside the ``service`` package (``pyproject.toml`` package-data); they are read
once, when first asked for, and answered with an ETag. Only the names found in that directory
are served (no path is ever joined from the request), and these routes are not part of the
OpenAPI document: they are not the API.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse

from service.models import error_body, shown

router = APIRouter(include_in_schema=False)

TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
}
_NAME = re.compile(r"^[a-z0-9][a-z0-9_-]*\.(html|js|css|svg|png)$")
# Everything from this origin only; blob: for the PNG / JSON downloads the page makes itself.
CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
    "connect-src 'self'; font-src 'none'; object-src 'none'; base-uri 'none'; form-action 'none'; "
    "frame-ancestors 'none'"
)


@dataclass(frozen=True)
class StaticFile:
    body: bytes
    media_type: str
    etag: str


@lru_cache(maxsize=1)
def files() -> dict[str, StaticFile]:
    """Every servable file of ``service/static`` by name, read once."""
    out: dict[str, StaticFile] = {}
    for entry in resources.files("service").joinpath("static").iterdir():
        name = entry.name
        if entry.is_file() and _NAME.match(name):
            body = entry.read_bytes()
            etag = '"' + hashlib.sha256(body).hexdigest()[:20] + '"'
            out[name] = StaticFile(body, TYPES["." + name.rsplit(".", 1)[1]], etag)
    return out


def _answer(request: Request, name: str) -> Response:
    f = files().get(name)
    if f is None:
        # the API's one error shape, here too
        return JSONResponse(error_body(f"no viewer file {shown(name)}"), status_code=404)
    headers = {
        "ETag": f.etag,
        "Cache-Control": "no-cache",  # revalidate: a new release is picked up at once
        "Content-Security-Policy": CSP,
        "X-Content-Type-Options": "nosniff",
        "Referrer-Policy": "no-referrer",
    }
    if request.headers.get("if-none-match") == f.etag:
        return Response(status_code=304, headers=headers)
    return Response(f.body, media_type=f.media_type, headers=headers)


@router.get("/")
async def index(request: Request) -> Response:
    return _answer(request, "index.html")


@router.get("/viewer/{name}")
async def static_file(request: Request, name: str) -> Response:
    return _answer(request, name)
