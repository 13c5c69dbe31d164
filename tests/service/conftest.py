"""Fixtures of the service tests (defined in svc_helpers, shared by the test modules)."""

from svc_helpers import redis_url, serve  # noqa: F401
