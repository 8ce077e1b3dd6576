"""Benchmarks: ``python -m edge.bench [NAME ...]`` runs each ``edge.bench.<name>`` module's
``main() -> dict`` and prints its figures. Speed targets live here, never in timed unit tests."""
