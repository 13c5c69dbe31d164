"""One router per resource: jobs, scenarios, health (healthz, readyz, metrics)."""
