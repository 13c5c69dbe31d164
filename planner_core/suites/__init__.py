"""Scenario collections beside the run: the built-in scenarios, the random generators, the
Moving AI / BARN importers and the independent scoring of results."""
