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
    with TestClient(create_app(Settings(queue_url="redis://127.0.0.1:1/0", retry_after_s=7))) as c:
        assert c.get("/healthz").status_code == 200
        r = c.get("/readyz")
        assert r.status_code == 503 and r.json()["redis"] is False
        assert r.headers["retry-after"] == "7"  # PATHCHASE_RETRY_AFTER_S, as every 503 of the service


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


def test_post_bodies_must_be_json_415(redis_url) -> None:
    body = json.dumps(TINY)
    with client(redis_url) as c:
        for ctype in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x"):
            r = c.post("/v1/jobs", content=body, headers={"content-type": ctype})
            assert r.status_code == 415 and "application/json" in r.json()["detail"][0]["message"], (ctype, r.text)
        assert c.post("/v1/jobs", content=body.encode(), headers={"content-type": ""}).status_code == 415
        assert c.get("/v1/jobs").json()["total"] == 0  # none of them was stored
        ok = c.post("/v1/jobs", content=body, headers={"content-type": "application/json; charset=utf-8"})
        assert ok.status_code == 202
        # a body-less POST (cancel) needs no Content-Type
        assert c.post(f"/v1/jobs/{ok.json()['id']}/cancel").json()["status"] == "cancelled"


def test_cross_site_posts_refused(redis_url) -> None:
    cross = {"Origin": "http://evil.test", "Sec-Fetch-Site": "cross-site"}
    with client(redis_url) as c:
        r = c.post("/v1/jobs", json=TINY, headers=cross)
        assert r.status_code == 403 and "PATHCHASE_CORS_ORIGINS" in r.json()["detail"][0]["message"]
        job = c.post("/v1/jobs", json=TINY, headers={"Sec-Fetch-Site": "same-origin"}).json()
        assert c.post(f"/v1/jobs/{job['id']}/cancel", headers=cross).status_code == 403
        assert c.get(f"/v1/jobs/{job['id']}").json()["status"] == "queued"
    with client(redis_url, cors_origins=["http://evil.test"]) as c:  # an origin the operator allowed
        assert c.post("/v1/jobs", json=TINY, headers=cross).status_code == 202


def test_oversized_headers_431(redis_url) -> None:
    with client(redis_url, max_header_bytes=8192) as c:
        r = c.get("/v1/jobs", headers={"X-Big": "a" * 200_000})
        assert r.status_code == 431 and r.json()["detail"][0]["message"].startswith("request headers larger")
        assert c.get("/v1/jobs", headers={"X-Small": "a" * 1000}).status_code == 200


def test_viewer_404_in_the_error_shape(redis_url) -> None:
    with client(redis_url) as c:
        r = c.get("/viewer/nope.js")
        assert r.status_code == 404 and r.json()["detail"][0]["message"].startswith("no viewer file")


@pytest.mark.parametrize("value", ["1000000000000000000000000000000", "-1", "abc", "1e3", "5"])
def test_bad_last_event_id_400(redis_url, value) -> None:
    with client(redis_url) as c:  # no worker: a queued job with 0 events stored
        job = c.post("/v1/jobs", json=TINY).json()
        r = c.get(f"/v1/jobs/{job['id']}/events", headers={"Last-Event-ID": value})
        assert r.status_code == 400 and r.json()["detail"][0]["field"] == "Last-Event-ID", r.text


def test_busy_pool_is_503_not_500_and_readyz_stays_ready(redis_url) -> None:
    with client(redis_url, redis_pool_size=2, redis_pool_timeout_s=0.2, retry_after_s=4) as c:
        pool = c.app.state.services.aredis.connection_pool
        held = [c.portal.call(pool.get_connection) for _ in range(2)]  # every pooled connection taken
        try:
            for path in ("/v1/jobs", "/v1/jobs/" + "0" * 32, "/metrics"):
                r = c.get(path)
                assert r.status_code == 503 and r.headers["retry-after"] == "4", (path, r.status_code, r.text)
                assert "busy" in r.json()["detail"][0]["message"]
            assert c.get("/readyz").status_code == 200  # Redis is reachable: the pool is only busy
        finally:
            for conn in held:
                c.portal.call(pool.release, conn)
        assert c.get("/v1/jobs").status_code == 200


def test_redis_down_is_503_with_retry_after() -> None:
    with TestClient(create_app(Settings(queue_url="redis://127.0.0.1:1/0", retry_after_s=6))) as c:
        for method, path in (("GET", "/v1/jobs"), ("GET", "/v1/jobs/" + "0" * 32), ("POST", "/v1/jobs"),
                             ("GET", "/v1/jobs/" + "0" * 32 + "/events"), ("GET", "/metrics")):
            r = c.request(method, path, json=TINY if method == "POST" else None)
            assert r.status_code == 503 and r.headers["retry-after"] == "6", (path, r.status_code, r.text)
            assert "unavailable" in r.json()["detail"][0]["message"]
