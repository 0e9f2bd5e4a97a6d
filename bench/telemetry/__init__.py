"""Telemetry: channel schemas, the incremental MCAP log, reading it back, CSV, Rerun views.

See docs/telemetry.md for how a log is organised and how to open it.
"""
