"""MJCF assets of the testbed (MuJoCo Menagerie conventions): scene, table, cups, bottle, pen, paper, human hand."""

from __future__ import annotations

from pathlib import Path

#: Directory holding the ``*.xml`` files.
ASSETS_DIR = Path(__file__).resolve().parent


def asset_path(name: str) -> Path:
    """Path of ``assets/<name>.xml``."""
    return ASSETS_DIR / f"{name}.xml"


__all__ = ["ASSETS_DIR", "asset_path"]
