"""Requirement checks, verdicts and reports."""
