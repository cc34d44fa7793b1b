"""Where the package data lives (the one home of CONF_DIR, re-exported by app/schema.py)."""

from __future__ import annotations

from pathlib import Path

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"  # hydra configs, genomes, ephemeris
