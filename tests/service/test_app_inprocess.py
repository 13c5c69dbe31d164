"""Limits and security of the app (``create_app`` with a TestClient) on a real redis-server:
bearer token, body size, queue depth, CORS; settings come in through the dependency."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from service import create_app
from service.settings import Settings, get_settings
from svc_helpers import TINY


def client(redis_url: str, **kw) -> TestClient:
    return TestClient(create_app(Settings(queue_url=redis_url, **kw)))


def test_bearer_token_on_v1_only(redis_url) -> None:
    with client(redis_url, api_token="s3cret") as c:
        r = c.get("/v1/jobs")
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
        assert r.json() == {"detail": [{"field": None, "message": "missing or wrong bearer token"}]}
        assert c.get("/v1/jobs", headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert c.post("/v1/jobs", json=TINY).status_code == 401
        assert c.get("/v1/jobs", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        good = {"Authorization": "Bearer s3cret"}
        job = c.post("/v1/jobs", json=TINY, headers=good).json()
        # the GET /v1/jobs/{id} fast path keeps the same rules and answers
        assert c.get(f"/v1/jobs/{job['id']}").status_code == 401
        assert c.get(f"/v1/jobs/{job['id']}", headers={"Authorization": "Bearer s3cre"}).status_code == 401
        assert c.get(f"/v1/jobs/{job['id']}", headers=good).json()["id"] == job["id"]
        assert c.get("/v1/jobs/" + "0" * 32, headers=good).status_code == 404
        assert c.get("/healthz").status_code == 200 and c.get("/metrics").status_code == 200


def test_body_size_limit_413(redis_url) -> None:
    with client(redis_url, max_body_bytes=4096) as c:
        doc = dict(TINY, name="x" * 5000)
        r = c.post("/v1/jobs", content=json.dumps(doc), headers={"content-type": "application/json"})
        assert r.status_code == 413 and "larger than 4096" in r.json()["detail"][0]["message"]

        def chunks():
            for _ in range(10):
                yield b" " * 1000

        assert c.post("/v1/jobs", content=chunks(), headers={"content-type": "application/json"}).status_code == 413  # no Content-Length
        assert c.post("/v1/jobs", json=TINY).status_code == 202


def test_queue_full_429_with_retry_after(redis_url) -> None:
    with client(redis_url, max_queued=2, retry_after_s=7) as c:  # no worker: jobs stay queued
        assert [c.post("/v1/jobs", json=TINY).status_code for _ in range(2)] == [202, 202]
        r = c.post("/v1/jobs", json=TINY)
        assert r.status_code == 429 and r.headers["retry-after"] == "7"
        assert "queue full" in r.json()["detail"][0]["message"]
        assert "pathchase_queue_depth 2.0" in c.get("/metrics").text


def test_no_cors_unless_configured(redis_url) -> None:
    pre = {"Origin": "http://example.test", "Access-Control-Request-Method": "GET"}
    with client(redis_url) as c:
        assert "access-control-allow-origin" not in c.get("/healthz", headers={"Origin": "http://example.test"}).headers
    with client(redis_url, cors_origins=["http://example.test"]) as c:
        r = c.options("/v1/jobs", headers=pre)
        assert r.headers["access-control-allow-origin"] == "http://example.test"


def test_settings_from_environment(monkeypatch) -> None:
    monkeypatch.setenv("PATHCHASE_MAX_QUEUED", "17")
    monkeypatch.setenv("PATHCHASE_CORS_ORIGINS", "http://a, http://b")
    get_settings.cache_clear()
    try:
        s = get_settings()
        assert s.max_queued == 17 and s.cors_origins == ["http://a", "http://b"]
    finally:
        get_settings.cache_clear()


def test_readiness_503_when_redis_is_gone() -> None:
    with TestClient(create_app(Settings(queue_url="redis://127.0.0.1:1/0"))) as c:
        assert c.get("/healthz").status_code == 200
        r = c.get("/readyz")
        assert r.status_code == 503 and r.json()["redis"] is False


def test_import_does_no_work() -> None:
    import subprocess
    import sys

    code = "import sys, service; assert 'fastapi' not in sys.modules and 'rq' not in sys.modules, sorted(sys.modules)"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("path", ["/v1/jobs/x", "/v1/jobs/x/result", "/v1/jobs/x/events"])
def test_unknown_ids_404_shape(redis_url, path) -> None:
    with client(redis_url) as c:
        r = c.get(path)
        assert r.status_code == 404 and r.json()["detail"][0]["field"] is None
