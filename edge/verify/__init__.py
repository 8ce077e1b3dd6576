"""Calibration and verification harness: scenario suites -> simulator -> replay pipeline -> metrics.

``metrics`` holds the pure metric definitions, ``suite`` runs scenarios through the simulator and the
full replay pipeline, ``report`` aggregates and writes ``metrics.json`` / ``report.md``, ``figures``
draws the paper's Figures 2-4.
"""
