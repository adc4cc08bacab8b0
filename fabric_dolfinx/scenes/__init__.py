"""Scenes: one module per simulation the CLI can run, and the registry the CLI reads.

A scene module defines NAME, SUMMARY, ``add_arguments(parser)`` and ``run(args, out, log) -> dict``
(the results; the CLI writes them to ``out/results.json``).
"""
from __future__ import annotations

import importlib

_MODULES = ["uniaxial_stretch", "bias_extension", "hemisphere_drape", "simple_shear", "pure_shear"]


def registry() -> dict:
    """name -> scene module."""
    mods = [importlib.import_module(f"{__name__}.{m}") for m in _MODULES]
    return {m.NAME: m for m in mods}
