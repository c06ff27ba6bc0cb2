"""The folder layering of the source tree (README, Architecture), checked from the code itself.

Each top-level folder may use only the folders listed for it in ALLOWED, through #include lines
and through the voxtrav:: targets its CMakeLists.txt links; tests/ and bench/ are not checked (they
may use anything). The allowed sets form the layers
    common <- ddsidl <- dds, codecs <- kernels, weights_format <- runtime <- client, planner,
    interop, model_export, bag, replay, tools <- sim_pipeline
with client and planner on common, ddsidl, dds and codecs only (find_package(voxtrav COMPONENTS
client)).
Inside runtime/, the stages' folders follow the flow: a folder uses only those before it in
RUNTIME_FLOW. The README's architecture table has a row for every top-level folder (tests/ and
bench/ mirror the others) and none for a folder that does not exist.
"""
import os
import re

import pytest

ROOT = os.environ.get("VOXTRAV_SOURCE_DIR",
                      os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

ALLOWED = {
    "common": set(),
    "ddsidl": set(),
    "dds": {"common", "ddsidl"},
    "codecs": {"common", "ddsidl"},
    "kernels": {"common"},
    "weights_format": {"common"},
    "runtime": {"common", "ddsidl", "dds", "codecs", "kernels", "weights_format"},
    "interop": {"common", "runtime"},
    "model_export": {"common", "kernels", "weights_format", "runtime"},
    "bag": {"common", "ddsidl", "dds"},
    "client": {"common", "ddsidl", "dds", "codecs", "bag"},  # bag: voxtrav-risk-listener --bag
    "planner": {"common", "ddsidl", "dds", "codecs", "client", "bag"},
    "replay": {"common", "ddsidl", "dds", "codecs", "kernels", "weights_format", "runtime", "bag"},
    "tools": {"common", "ddsidl", "dds", "codecs", "runtime", "client"},
    "sim_pipeline": {"common", "ddsidl", "dds", "codecs", "kernels", "weights_format", "runtime",
                     "interop", "model_export", "bag"},
}
# Public header roots (include/voxtrav/<dir>/) that are not named after their folder.
HEADER_DIRS = {"sim": "sim_pipeline"}
RUNTIME_FLOW = ["input", "map", "network", "postprocess", "output", "pipeline"]
SOURCE_EXT = (".cpp", ".hpp", ".h", ".cc")
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)


def idl_packages():
    return set(os.listdir(os.path.join(ROOT, "ddsidl", "idl")))


def folder_of_include(path, idl):
    """The top-level folder a quoted include names, or None (system, local or generated-local)."""
    parts = path.split("/")
    if parts[0] == "voxtrav" and len(parts) > 2:
        return HEADER_DIRS.get(parts[1], parts[1])
    if parts[0] in idl:
        return "ddsidl"
    return None


def sources(folder):
    for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
        for f in files:
            if f.endswith(SOURCE_EXT):
                yield os.path.join(dirpath, f)


def target_folders():
    """voxtrav::<name> -> the folder whose CMakeLists.txt defines it (voxtrav_library or an
    alias)."""
    out = {}
    for folder in ALLOWED:
        for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
            if "CMakeLists.txt" in files:
                text = open(os.path.join(dirpath, "CMakeLists.txt")).read()
                for name in re.findall(r"voxtrav_library\(\s*(\w+)", text):
                    out[name] = folder
                for name in re.findall(r"add_library\(\s*voxtrav::(\w+)\s+ALIAS", text):
                    out[name] = folder
    return out


def uncommented(cmake_text):
    return "\n".join(line.split("#", 1)[0] for line in cmake_text.splitlines())


def edges():
    """(from folder, to folder, where) for every include and every voxtrav:: link across folders."""
    idl = idl_packages()
    targets = target_folders()
    found = []
    for folder in ALLOWED:
        for path in sources(folder):
            for inc in INCLUDE.findall(open(path, errors="replace").read()):
                to = folder_of_include(inc, idl)
                if to is not None and to != folder:
                    found.append((folder, to, f"{os.path.relpath(path, ROOT)}: #include \"{inc}\""))
        for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
            if "CMakeLists.txt" not in files:
                continue
            cm = os.path.join(dirpath, "CMakeLists.txt")
            for name in re.findall(r"voxtrav::(\w+)", uncommented(open(cm).read())):
                to = targets.get(name)
                assert to is not None, f"{cm}: voxtrav::{name} is defined by no voxtrav_library"
                if to != folder:
                    found.append((folder, to, f"{os.path.relpath(cm, ROOT)}: voxtrav::{name}"))
    return found


def violations(found, allowed):
    return [f"{a} -> {b} ({where})" for a, b, where in found
            if a in allowed and b not in allowed[a]]


def cycle(allowed):
    """A cycle in the allowed graph as a list of folders, or None."""
    state = {}

    def visit(n, stack):
        state[n] = 1
        for m in sorted(allowed.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m] if m in stack else [n, m]
            if state.get(m) is None:
                c = visit(m, stack + [m])
                if c:
                    return c
        state[n] = 2
        return None

    for n in sorted(allowed):
        if state.get(n) is None:
            c = visit(n, [n])
            if c:
                return c
    return None


def test_allowed_layers_have_no_cycle():
    assert cycle(ALLOWED) is None


def test_folders_use_only_lower_layers():
    bad = violations(edges(), ALLOWED)
    assert not bad, "layering violations:\n  " + "\n  ".join(bad)


def test_the_check_catches_a_violation_and_a_cycle():
    # The checker itself: an upward include is reported, a cycle is found.
    assert violations([("dds", "runtime", "x.hpp")], ALLOWED) == ["dds -> runtime (x.hpp)"]
    assert violations([("runtime", "dds", "x.hpp")], ALLOWED) == []
    assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) is not None
    assert folder_of_include("voxtrav/sim/scene.hpp", set()) == "sim_pipeline"
    assert folder_of_include("sensor_msgs/msg/PointCloud2.h", {"sensor_msgs"}) == "ddsidl"


def runtime_stage(path):
    m = re.match(r"runtime/(?:src|include/voxtrav/runtime)/([^/]+)/", path)
    return m.group(1) if m else None


def test_runtime_stages_follow_the_flow():
    bad = []
    for path in sources("runtime"):
        rel = os.path.relpath(path, ROOT)
        stage = runtime_stage(rel)
        if stage is None:
            continue
        assert stage in RUNTIME_FLOW, f"{rel}: runtime/{stage} is not in RUNTIME_FLOW"
        for inc in INCLUDE.findall(open(path, errors="replace").read()):
            m = re.match(r"voxtrav/runtime/([^/]+)/", inc)
            if m and RUNTIME_FLOW.index(m.group(1)) > RUNTIME_FLOW.index(stage):
                bad.append(f"{rel}: #include \"{inc}\"")
    assert not bad, "runtime stages include later stages:\n  " + "\n  ".join(bad)


def test_readme_architecture_table_matches_the_tree():
    readme = open(os.path.join(ROOT, "README.md")).read()
    section = readme.split("## Architecture", 1)[1].split("\n## ", 1)[0]
    rows = set(re.findall(r"^\| `([a-z_]+)/` \|", section, re.M))
    # Every top-level folder but tests/ and bench/ (they mirror the others) and build trees.
    folders = {f for f in os.listdir(ROOT) if os.path.isdir(os.path.join(ROOT, f))
               and not f.startswith(".") and f not in ("tests", "bench")
               and not f.startswith("build")}
    missing = sorted((folders | set(ALLOWED)) - rows)
    assert not missing, f"README's architecture table has no row for {missing}"
    gone = sorted(r for r in rows if not os.path.isdir(os.path.join(ROOT, r)))
    assert not gone, f"README's architecture table names folders that do not exist: {gone}"


if __name__ == "__main__":
    raise SystemExit(pytest.main([__file__, "-q"]))
