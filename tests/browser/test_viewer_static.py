"""The viewer's files without a browser: served by the app (``GET /``, ``/viewer/*``) with the right
types and a strict Content-Security-Policy, shipped in the package, offline (no URL to anywhere),
every module import resolvable, and the same colours as ``clients.render``."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service import create_app
from service.settings import Settings

REPO = Path(__file__).resolve().parents[2]
STATIC = REPO / "service" / "static"


@pytest.fixture(scope="module")
def client() -> TestClient:
    # no `with`: the lifespan (Redis) is not started; the viewer's routes need none of it
    return TestClient(create_app(Settings(queue_url="redis://127.0.0.1:1/0", api_token="s3cret")))


def test_index_and_files_are_served_with_csp(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    csp = r.headers["content-security-policy"]
    assert "default-src 'none'" in csp and "script-src 'self'" in csp and "connect-src 'self'" in csp
    assert '<script type="module" src="viewer/main.js">' in r.text
    for name, kind in [("main.js", "text/javascript"), ("viewer.css", "text/css"), ("favicon.svg", "image/svg+xml")]:
        f = client.get(f"/viewer/{name}")
        assert f.status_code == 200 and f.headers["content-type"].startswith(kind), name
        assert client.get(f"/viewer/{name}", headers={"If-None-Match": f.headers["etag"]}).status_code == 304
    # no token needed for the page itself (it asks for one), only for /v1
    assert client.get("/v1/jobs").status_code == 401


@pytest.mark.parametrize("path", ["/viewer/nope.js", "/viewer/..%2Fapp.py", "/viewer/../app.py", "/viewer/.hidden.js",
                                  "/viewer/%2e%2e%2f%2e%2e%2fpyproject.toml", "/viewer/INDEX.HTML"])
def test_only_the_static_files_are_served(client: TestClient, path: str) -> None:
    assert client.get(path).status_code == 404


def test_viewer_routes_are_not_in_the_openapi_document(client: TestClient) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    assert "/" not in paths and not any(p.startswith("/viewer") for p in paths)


def test_no_external_reference_and_no_inline_code() -> None:
    files = sorted(p for p in STATIC.iterdir() if p.suffix in {".html", ".js", ".css", ".svg"})
    assert {"index.html", "main.js", "viewer.css"} <= {p.name for p in files}
    for p in files:
        text = p.read_text()
        urls = [u for u in re.findall(r"(?:https?:)?//[\w.-]+\.[a-z]{2,}[^\s\"')]*", text) if u != "http://www.w3.org/2000/svg"]
        assert urls == [], (p.name, urls)
        if p.suffix == ".css":
            assert "@import" not in text and "url(" not in text, p.name  # no fonts or images fetched by CSS
    html = (STATIC / "index.html").read_text()
    assert re.findall(r"<script(?![^>]*\bsrc=)[^>]*>", html) == []  # no inline script (the CSP forbids it)
    assert " style=" not in html and "<style" not in html and " on" + "click=" not in html


def test_module_imports_resolve() -> None:
    for p in STATIC.glob("*.js"):
        for spec in re.findall(r"^import .* from \"(.+?)\";", p.read_text(), flags=re.M):
            assert spec.startswith("./") and (STATIC / spec[2:]).is_file(), (p.name, spec)


def test_colours_are_those_of_clients_render() -> None:
    from clients.render import COLOURS

    block = re.search(r"export const COLOURS = \{(.*?)\};", (STATIC / "scene.js").read_text(), flags=re.S)
    assert block
    js = dict(re.findall(r"(\w+): \"(#[0-9A-Fa-f]{6})\"", block.group(1)))
    assert js == COLOURS


# That the wheel ships these files (and the installed service serves them): tests/packaging/test_wheel.py.
