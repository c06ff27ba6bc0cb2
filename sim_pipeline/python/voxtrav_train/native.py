"""Imports the pybind11 module _voxtrav_native (sim_pipeline/bindings).

Search order: $VOXTRAV_NATIVE_DIR, then <repo>/build/release/python. The extension file is loaded
from that folder by path (importlib's ExtensionFileLoader), so sys.path is not touched; the module
is registered in sys.modules as `_voxtrav_native`, so a later `import _voxtrav_native` gets the
same module. Raises ImportError naming both places when the module is not built (build it with
`scripts/test` or `cmake --build build/release --target _voxtrav_native`).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys

NAME = "_voxtrav_native"
# The checkout this file lies in (sim_pipeline/python/voxtrav_train/native.py): only the default
# places of built files (build/release/...) derive from it; an installed copy points elsewhere, and
# then $VOXTRAV_NATIVE_DIR (and $VOXTRAV_MODEL_TOOL for export) name them.
REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def _find(dirs):
    """The first <dir>/_voxtrav_native<suffix> of this interpreter's extension suffixes, or None."""
    for d in dirs:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = os.path.join(d, NAME + suffix)
            if os.path.isfile(path):
                return path
    return None


def _load():
    if NAME in sys.modules:
        return sys.modules[NAME]
    dirs = [d for d in (os.environ.get("VOXTRAV_NATIVE_DIR"),
                        os.path.join(REPO, "build", "release", "python")) if d]
    path = _find(dirs)
    if path is None:
        raise ImportError(f"{NAME} not found in {dirs}: build target {NAME}", name=NAME)
    try:
        spec = importlib.util.spec_from_file_location(
            NAME, path, loader=importlib.machinery.ExtensionFileLoader(NAME, path))
        module = importlib.util.module_from_spec(spec)
        sys.modules[NAME] = module
        spec.loader.exec_module(module)
    except ImportError as e:
        sys.modules.pop(NAME, None)
        raise ImportError(f"{NAME} at {path} does not load: build target {NAME} ({e})",
                          name=NAME, path=path) from e
    return module


native = _load()
