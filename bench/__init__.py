"""Prox-1 ADCS integrated test bench."""

__version__ = "0.1.0"
