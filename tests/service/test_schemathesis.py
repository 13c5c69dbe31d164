"""Generated requests from ``/openapi.json`` (schemathesis) against a live API: no 500, ever.

An API-only server (``--workers 0``): generated scenarios are accepted or rejected, never run.
Bounded: a fixed number of examples per operation, no deadline per example. (schemathesis'
own pytest plugin is not used: it does not work with pytest 9 yet; its strategies are.)
"""

from __future__ import annotations

import pytest

schemathesis = pytest.importorskip("schemathesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis.errors import Unsatisfiable  # noqa: E402

from svc_helpers import Server  # noqa: E402

EXAMPLES = 30


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    srv = Server(tmp_path_factory.mktemp("fuzz"), "--workers", "0", "--data-dir", str(tmp_path_factory.mktemp("fuzzdata")),
                 env={"PATHCHASE_MAX_QUEUED": "1000000"})
    srv.start()
    yield srv
    srv.stop()


def test_no_server_error_on_generated_requests(live) -> None:
    schema = schemathesis.openapi.from_url(live.url + "/openapi.json")
    seen = []
    modes = [schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE]
    for result, mode in [(r, m) for r in schema.get_all_operations() for m in modes]:
        op = result.ok()
        seen.append(f"{op.method.upper()} {op.path}")

        @given(case=op.as_strategy(generation_mode=mode))
        @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True,
                  database=None)
        def check(case) -> None:
            response = case.call(base_url=live.url, timeout=30)
            assert response.status_code < 500, (case.method, case.formatted_path, response.status_code, response.text[:500])

        try:
            check()
        except Unsatisfiable:  # negative mode on an operation without inputs: nothing to break
            assert mode is schemathesis.GenerationMode.NEGATIVE
    assert "POST /v1/jobs" in seen and len(seen) >= 10, seen
