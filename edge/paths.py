"""Where the repository's data directories are (config/, dbc/), for the embedded defaults."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
CONFIG_DIR = REPO_ROOT / "config"
DBC_DIR = REPO_ROOT / "dbc"
DEFAULT_CONFIG = CONFIG_DIR / "default.yaml"
SCENARIO_DIR = CONFIG_DIR / "scenarios"
SCHEMA_DIR = CONFIG_DIR / "schemas"
