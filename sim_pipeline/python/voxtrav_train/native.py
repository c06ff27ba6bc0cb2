"""Imports the pybind11 module _voxtrav_native (sim_pipeline/bindings).

Search order: $VOXTRAV_NATIVE_DIR, then <repo>/build/release/python. Raises ImportError naming
both places when the module is not built (build it with `scripts/test` or
`cmake --build build/release --target _voxtrav_native`).
"""

from __future__ import annotations

import importlib
import os
import sys

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def _load():
    dirs = [d for d in (os.environ.get("VOXTRAV_NATIVE_DIR"),
                        os.path.join(REPO, "build", "release", "python")) if d]
    for d in dirs:
        if os.path.isdir(d) and d not in sys.path:
            sys.path.insert(0, d)
    try:
        return importlib.import_module("_voxtrav_native")
    except ImportError as e:
        raise ImportError(f"_voxtrav_native not found in {dirs}: build target _voxtrav_native "
                          f"({e})") from e


native = _load()
