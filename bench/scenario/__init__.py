"""Scenario files: schema, loading and validation with clear errors (docs/scenarios.md).

Use `bench.scenario.loader.load_scenario`; this package init stays import-free so that
flight software can use `bench.scenario.fields` for its own Config without pulling in the
loader (which knows about the truth side's metrics).
"""
