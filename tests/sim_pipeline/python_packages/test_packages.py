"""The Python packages as packages: voxtrav_train (sim_pipeline/python) and voxtrav_weights
(weights_format/python).

- Their modules' import graph has no cycle (every import counts, also one inside a function: a
  lazy import only hides a cycle), and voxtrav_weights imports nothing of voxtrav_train.
- No module edits sys.path (the native module is loaded by path, voxtrav_train/native.py).
- Both install offline with Debian's pip from their pyproject.toml (--no-deps
  --no-build-isolation --no-index --target) and import from there alone; their versions are the
  CMake project's.
- The numbers they share with C++ (voxtrav_train/constants.py, voxtrav_weights.py) equal the
  compiled C++ values, printed by voxtrav-python-constants ($VOXTRAV_CXX_CONSTANTS, cxx_constants.cpp),
  and the window is written as a literal only once.

Run by ctest (sim_pipeline_python_packages) with Debian's /usr/bin/python3; PYTHONPATH names both
source folders, $VOXTRAV_NATIVE_DIR the built _voxtrav_native when there is one.
"""

import ast
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
PACKAGES = {"voxtrav_train": ROOT / "sim_pipeline" / "python",
            "voxtrav_weights": ROOT / "weights_format" / "python"}


# --- import graph --------------------------------------------------------------------------------

def modules(packages):
    """{module name: source file} of top-level packages or modules {name: folder holding it}."""
    out = {}
    for name, folder in packages.items():
        pkg = folder / name
        if pkg.is_dir():
            for f in sorted(pkg.rglob("*.py")):
                parts = list(f.relative_to(folder).with_suffix("").parts)
                if parts[-1] == "__init__":
                    parts.pop()
                out[".".join(parts)] = f
        else:
            out[name] = folder / f"{name}.py"
    return out


def imports(name, path, known):
    """The modules of `known` that module `name` (file `path`) imports anywhere in its body. An
    import of a submodule counts as an edge to it, not to its parent packages."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    got = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            got.update(a.name for a in node.names if a.name in known)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1])
                mod = f"{base}.{node.module}" if node.module else base
            else:
                mod = node.module
            for a in node.names:
                if f"{mod}.{a.name}" in known:
                    got.add(f"{mod}.{a.name}")
                elif mod in known:
                    got.add(mod)
    got.discard(name)
    return got


def graph(packages):
    known = modules(packages)
    return {m: imports(m, p, known) for m, p in known.items()}


def cycles(g):
    """Every strongly connected component of more than one module (or a module importing itself),
    each as a sorted list."""
    index, low, on, stack, out = {}, {}, set(), [], []

    def visit(u):
        index[u] = low[u] = len(index)
        stack.append(u)
        on.add(u)
        for v in sorted(g[u]):
            if v not in index:
                visit(v)
                low[u] = min(low[u], low[v])
            elif v in on:
                low[u] = min(low[u], index[v])
        if low[u] == index[u]:
            comp = []
            while True:
                v = stack.pop()
                on.discard(v)
                comp.append(v)
                if v == u:
                    break
            if len(comp) > 1 or u in g[u]:
                out.append(sorted(comp))

    for u in sorted(g):
        if u not in index:
            visit(u)
    return out


def test_the_graph_sees_a_lazy_cycle(tmp_path):
    pkg = tmp_path / "p"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .a import g\n")
    (pkg / "c.py").write_text("import p.a\n")
    (tmp_path / "top.py").write_text("import p.c\n")
    g = graph({"p": tmp_path, "top": tmp_path})
    assert g["p.c"] == {"p.a"} and g["top"] == {"p.c"}
    assert cycles(g) == [["p.a", "p.b"]]


def test_no_import_cycles():
    g = graph(PACKAGES)
    assert "voxtrav_train.model" in g and "voxtrav_weights" in g
    assert cycles(g) == []


def test_voxtrav_weights_is_the_lower_layer():
    g = graph(PACKAGES)
    assert "voxtrav_weights" in g["voxtrav_train.model"]
    assert not any(m.startswith("voxtrav_train") for m in g["voxtrav_weights"])


def test_no_sys_path_edits():
    bad = []
    for name, path in modules(PACKAGES).items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            text = ast.unparse(node) if isinstance(node, (ast.Call, ast.Assign, ast.AugAssign)) else ""
            if re.search(r"\bsys\.path\s*(\.(insert|append|extend|remove)\(|\[.*\]\s*=(?!=)|\+=|=(?!=))", text) or \
                    re.search(r"\bsite\.addsitedir\(", text):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {text}")
    assert bad == []


# --- offline install -----------------------------------------------------------------------------

def cmake_version():
    m = re.search(r"project\(voxtrav VERSION ([0-9.]+)", (ROOT / "CMakeLists.txt").read_text())
    return m.group(1)


def test_pyproject_versions_are_the_cmake_project_version():
    for folder in PACKAGES.values():
        m = re.search(r'^version = "([^"]+)"', (folder / "pyproject.toml").read_text(), re.M)
        assert m and m.group(1) == cmake_version(), folder


def run_python(code, env, cwd):
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True)


def test_install_offline_and_import(tmp_path):
    src = tmp_path / "src"
    ignore = shutil.ignore_patterns("__pycache__", "build", "dist", "*.egg-info")
    for name, folder in PACKAGES.items():  # a copy: setuptools builds in the source folder
        shutil.copytree(folder, src / name, ignore=ignore)
    site = tmp_path / "site"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VOXTRAV_NATIVE_DIR")}
    env.update(PYTHONNOUSERSITE="1", PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INDEX="1")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                        "--no-index", "--no-cache-dir", "--target", str(site),
                        str(src / "voxtrav_weights"), str(src / "voxtrav_train")],
                       env=env, cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    env["PYTHONPATH"] = str(site)
    r = run_python(
        "import importlib.metadata as md, json, voxtrav_weights, voxtrav_train\n"
        "from voxtrav_train import constants, crops, labels, dataset, digests\n"
        "print(json.dumps({'files': [voxtrav_weights.__file__, voxtrav_train.__file__, crops.__file__],\n"
        "                  'versions': [md.version('voxtrav-weights'), md.version('voxtrav-train')],\n"
        "                  'requires': md.requires('voxtrav-train'), 'window': crops.WINDOW}))\n",
        env, tmp_path)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert all(f.startswith(str(site)) for f in got["files"]), got["files"]
    assert got["versions"] == [cmake_version()] * 2
    assert "voxtrav-weights" in got["requires"]
    assert tuple(got["window"]) == (80, 80, 40)
    # The installed copy is outside any checkout: without $VOXTRAV_NATIVE_DIR there is no native
    # module to find, and the error names where it looked.
    r = run_python("import voxtrav_train.native", env, tmp_path)
    assert r.returncode != 0 and "_voxtrav_native not found in" in r.stderr, r.stderr
    native_dir = os.environ.get("VOXTRAV_NATIVE_DIR")
    if native_dir:
        env["VOXTRAV_NATIVE_DIR"] = native_dir
        r = run_python(
            "import sys\n"
            "before = list(sys.path)\n"
            "import voxtrav_weights as vw\n"
            "from voxtrav_train import evaluate, export, model, train\n"
            "import _voxtrav_native\n"
            "assert model.native is _voxtrav_native and sys.path == before\n"
            "model.VoxtravNet(model.architecture()).eval().to_model_file('m.vxw', {})\n"
            "print(vw.read('m.vxw').arch.input_dims, _voxtrav_native.__file__)\n",
            env, tmp_path)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith("(80, 80, 40) " + native_dir), r.stdout


# --- numbers shared with C++ ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def cxx():
    tool = os.environ.get("VOXTRAV_CXX_CONSTANTS")
    assert tool and os.access(tool, os.X_OK), "VOXTRAV_CXX_CONSTANTS must name voxtrav-python-constants"
    return json.loads(subprocess.run([tool], capture_output=True, text=True, check=True).stdout)


def test_window_and_label_codes_match_cxx(cxx):
    from voxtrav_train import constants as c, crops, labels
    assert c.WINDOW == tuple(cxx["window"]) and c.WINDOW_CELLS == cxx["window_cells"]
    assert crops.WINDOW is c.WINDOW and crops.MAX_VOXELS == c.WINDOW_CELLS
    assert (c.STATUS_PLACED, c.STATUS_STAND_FAILED, c.STATUS_PRESCREENED) == \
        (cxx["status"]["placed"], cxx["status"]["stand_failed"], cxx["status"]["prescreened"])
    assert (labels.STATUS_PLACED, labels.STATUS_STAND_FAILED, labels.STATUS_PRESCREENED) == \
        (c.STATUS_PLACED, c.STATUS_STAND_FAILED, c.STATUS_PRESCREENED)
    cmd = cxx["commands"]
    assert c.NUM_COMMANDS == cmd["count"]
    # labels.CMD_DIR is indexed by Command: forward, backward, left, right.
    assert [cmd[k] for k in ("forward", "backward", "left", "right")] == [0, 1, 2, 3]
    assert labels.CMD_DIR.tolist() == [0.0, np.pi, 0.5 * np.pi, -0.5 * np.pi]
    assert (c.TYPE_TABLE, c.TYPE_LOW_CEILING) == (cxx["object_type"]["table"], cxx["object_type"]["low_ceiling"])
    assert (c.SHAPE_BOX, c.SHAPE_CYLINDER) == (cxx["shape"]["box"], cxx["shape"]["cylinder"])


def test_model_file_numbers_match_cxx(cxx):
    import voxtrav_weights as vw
    w = cxx["weights"]
    assert vw.MAGIC == w["magic"].encode()
    assert [vw.FORMAT_MAJOR, vw.FORMAT_MINOR] == w["format"] and [vw.QUANT_MAJOR, vw.QUANT_MINOR] == w["quant"]
    assert (vw.HEADER_BYTES, vw.ALIGN, vw.MAX_HEADER, vw.MAX_ENTRIES, vw.MAX_VALUE, vw.MAX_ELEMENTS,
            vw.MAX_LEVELS) == (w["header_bytes"], w["data_alignment"], w["max_header_size"], w["max_entries"],
                               w["max_value_size"], w["max_elements"], w["max_levels"])
    assert {str(d): code for d, code in vw.DTYPE_CODES.items()} == \
        {"float32": w["dtypes"]["f32"], "int8": w["dtypes"]["i8"], "int32": w["dtypes"]["i32"]}
    assert (vw.META_INT, vw.META_DOUBLE, vw.META_STRING, vw.META_INTS, vw.META_DOUBLES) == \
        tuple(w["meta_types"][k] for k in ("int", "double", "string", "ints", "doubles"))
    a = vw.Architecture()
    want = cxx["architecture"]
    got = {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in vars(a).items()}
    assert got == want
    # The model file's default input is the runtime's window.
    assert list(vw.DEFAULT_INPUT_DIMS) == cxx["window"]


def test_the_window_is_one_literal():
    """(80, 80, 40) as a tuple or list of constants appears once, in voxtrav_weights."""
    found = []
    for path in modules(PACKAGES).values():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.Tuple, ast.List)) and \
                    [getattr(e, "value", None) for e in node.elts] == [80, 80, 40]:
                found.append((path, node.lineno))
    assert [p for p, _ in found] == [PACKAGES["voxtrav_weights"] / "voxtrav_weights.py"], found
