"""Reproductions of the seed's figures and tables: ``python -m benchmarks.paper.<name>``."""
