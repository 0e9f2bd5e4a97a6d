"""Onboard navigation: GPS fixes filtered and propagated by an onboard orbit model."""
