"""The ROS 2 views and launch file of deploy/ros2 (and the voxtrav_msgs package sources) as
installed, against the names the code uses. No ROS 2 installation needed.

  python3 views_test.py BUILD_DIR TOPIC_NAMES VOXTRAV_PLAN VOXTRAV CONFIG MODEL

BUILD_DIR: the build tree (its deploy/ and ddsidl/ install scripts are run into a scratch
prefix); TOPIC_NAMES: deploy_topic_names (the daemon's configuration as CONFIG loads, the client's
topic constants); VOXTRAV_PLAN: its --help gives the planner's path and goal topics; VOXTRAV and
MODEL: the daemon and a model, to check that the launch file's command line starts it
(--check-config). Checks:
  - installed: share/voxtrav/{rviz/voxtrav.rviz, foxglove/voxtrav_layout.json,
    launch/voxtrav.launch.py, ros2/voxtrav_msgs/...}, identical to the sources;
  - voxtrav.rviz is YAML: Fixed Frame = the odom frame, the view follows the base frame, the risk
    cloud display on the risk topic (reliable, as the daemon writes it) as boxes of the map
    resolution coloured by `risk` on a range pinned to 0..1, an enabled TF display, the planner
    path display and the goal tool on the planner's topics; every topic it names is one of the code's;
  - the Foxglove layout is JSON with the same topics, field, range and frames, and every topic it
    names is one of the code's;
  - voxtrav.launch.py compiles (/usr/bin/python3 -m py_compile) and, run against stand-ins of the
    launch API, declares config / model / voxtrav / rviz with the documented defaults, builds
    `voxtrav --config C [--model M]` and rviz2 -d the installed .rviz; that command line passes the
    daemon's --check-config.
"""

import atexit
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import types

import yaml

build_dir, topic_names, plan_tool, voxtrav, config, model = sys.argv[1:7]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


# -- the code's names --------------------------------------------------------------------------
names = json.loads(subprocess.run([topic_names, config], check=True, capture_output=True,
                                  text=True).stdout)
plan_help = subprocess.run([plan_tool, "--help"], check=True, capture_output=True, text=True).stdout


def cli_default(option):
    # CLI11 prints a captured default as "--opt TEXT=value" (older versions: "--opt TEXT [value]").
    m = re.search(rf"{re.escape(option)} [A-Z]+(?:=(\S+)| \[([^\]]*)\])", plan_help)
    if not m:
        sys.exit(f"FAIL: no default of {option} in voxtrav-plan --help:\n{plan_help}")
    return m.group(1) if m.group(1) is not None else m.group(2)


path_topic = cli_default("--path-topic")
goal_topic = cli_default("--goal-topic")
check(names["risk_topic"] == names["client_risk_cloud_topic"] and
      names["native_risk_topic"] == names["client_risk_map_topic"],
      f"the daemon's output topics {names['risk_topic']}, {names['native_risk_topic']} differ from "
      f"the client's {names['client_risk_cloud_topic']}, {names['client_risk_map_topic']}")
known_topics = {names["risk_topic"], names["native_risk_topic"], names["diagnostics_topic"],
                names["pose_topic"], path_topic, goal_topic, *names["sensor_topics"]}

# -- install into a scratch prefix -------------------------------------------------------------
prefix = tempfile.mkdtemp(prefix="voxtrav_views_")
atexit.register(shutil.rmtree, prefix, True)
for sub in ("deploy", "ddsidl"):
    subprocess.run(["cmake", f"-DCMAKE_INSTALL_PREFIX={prefix}", "-P",
                    os.path.join(build_dir, sub, "cmake_install.cmake")],
                   check=True, stdout=subprocess.DEVNULL)
share = os.path.join(prefix, "share", "voxtrav")
source_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
installed = {
    "rviz/voxtrav.rviz": "deploy/ros2/rviz/voxtrav.rviz",
    "foxglove/voxtrav_layout.json": "deploy/ros2/foxglove/voxtrav_layout.json",
    "launch/voxtrav.launch.py": "deploy/ros2/launch/voxtrav.launch.py",
    "ros2/voxtrav_msgs/package.xml": "ddsidl/ros2/voxtrav_msgs/package.xml",
    "ros2/voxtrav_msgs/CMakeLists.txt": "ddsidl/ros2/voxtrav_msgs/CMakeLists.txt",
    "ros2/voxtrav_msgs/msg/RiskMap.msg": "ddsidl/ros2/voxtrav_msgs/msg/RiskMap.msg",
    "ros2/voxtrav_msgs/msg/RiskVoxel.msg": "ddsidl/ros2/voxtrav_msgs/msg/RiskVoxel.msg",
}
for rel, src in installed.items():
    dst = os.path.join(share, rel)
    if check(os.path.isfile(dst), f"not installed: share/voxtrav/{rel}"):
        with open(dst, "rb") as a, open(os.path.join(source_root, src), "rb") as b:
            check(a.read() == b.read(), f"share/voxtrav/{rel} differs from {src}")
if failures:
    sys.exit("FAIL:\n  " + "\n  ".join(failures))

# -- RViz --------------------------------------------------------------------------------------
with open(os.path.join(share, "rviz", "voxtrav.rviz")) as f:
    rviz = yaml.safe_load(f)
vm = rviz["Visualization Manager"]
check(vm["Global Options"]["Fixed Frame"] == names["odom_frame"],
      f"RViz Fixed Frame {vm['Global Options']['Fixed Frame']} != {names['odom_frame']}")
check(vm["Views"]["Current"].get("Target Frame") == names["base_frame"],
      f"RViz view Target Frame {vm['Views']['Current'].get('Target Frame')} != {names['base_frame']}")
displays = {d["Class"]: d for d in vm["Displays"]}
cloud = displays.get("rviz_default_plugins/PointCloud2")
if check(cloud is not None, "RViz: no PointCloud2 display"):
    expected = {
        ("Topic", "Value"): names["risk_topic"],
        ("Topic", "Reliability Policy"): "Reliable",
        ("Topic", "Durability Policy"): "Volatile",
        ("Enabled",): True,
        ("Style",): "Boxes",
        ("Size (m)",): names["resolution_m"],
        ("Color Transformer",): "Intensity",
        ("Channel Name",): "risk",
        ("Autocompute Intensity Bounds",): False,
        ("Min Intensity",): 0,
        ("Max Intensity",): 1,
        ("Use rainbow",): False,
        ("Min Color",): "0; 255; 0",
        ("Max Color",): "255; 0; 0",
    }
    for keys, want in expected.items():
        got = cloud
        for k in keys:
            got = got.get(k) if isinstance(got, dict) else None
        check(got == want, f"RViz risk cloud {'/'.join(keys)} = {got!r}, expected {want!r}")
tf = displays.get("rviz_default_plugins/TF")
check(tf is not None and tf.get("Enabled") is True, "RViz: no enabled TF display")
path = displays.get("rviz_default_plugins/Path")
check(path is not None and path.get("Enabled") is True and path["Topic"]["Value"] == path_topic,
      f"RViz: no enabled Path display on {path_topic}")
goal = [t for t in vm["Tools"] if t["Class"] == "rviz_default_plugins/SetGoal"]
check(len(goal) == 1 and goal[0]["Topic"]["Value"] == goal_topic,
      f"RViz: the goal tool does not publish on {goal_topic}")


def topic_values(node):
    """Every 'Topic: {Value: ...}' in the RViz tree."""
    if isinstance(node, dict):
        if isinstance(node.get("Topic"), dict) and "Value" in node["Topic"]:
            yield node["Topic"]["Value"]
        for v in node.values():
            yield from topic_values(v)
    elif isinstance(node, list):
        for v in node:
            yield from topic_values(v)


for t in topic_values(rviz):
    check(t in known_topics, f"RViz names topic {t}, which is none of the code's {sorted(known_topics)}")

# -- Foxglove ----------------------------------------------------------------------------------
with open(os.path.join(share, "foxglove", "voxtrav_layout.json")) as f:
    fox = json.load(f)
panels = fox["configById"]
three_d = [v for k, v in panels.items() if k.startswith("3D!")]
if check(len(three_d) == 1, "Foxglove: not exactly one 3D panel"):
    p = three_d[0]
    risk = p["topics"].get(names["risk_topic"], {})
    for key, want in {"visible": True, "colorField": "risk", "colorMode": "gradient",
                      "minValue": 0, "maxValue": 1}.items():
        check(risk.get(key) == want, f"Foxglove risk cloud {key} = {risk.get(key)!r}, expected {want!r}")
    check(p["topics"].get(path_topic, {}).get("visible") is True, f"Foxglove: {path_topic} not shown")
    check(p.get("followTf") == names["base_frame"], f"Foxglove followTf {p.get('followTf')}")
    check(p["layers"]["grid"].get("frameId") == names["odom_frame"], "Foxglove grid not in the odom frame")
    check(p["publish"].get("poseTopic") == goal_topic, f"Foxglove publishes poses on {p['publish'].get('poseTopic')}")
diag = [v for k, v in panels.items() if k.startswith("DiagnosticSummary!")]
check(len(diag) == 1 and diag[0]["topicToRender"] == names["diagnostics_topic"],
      f"Foxglove: no diagnostics summary on {names['diagnostics_topic']}")
raw = [v for k, v in panels.items() if k.startswith("RawMessages!")]
check(len(raw) == 1 and raw[0]["topicPath"].split(".")[0] == names["native_risk_topic"],
      f"Foxglove: no raw message panel on {names['native_risk_topic']}")


def layout_panels(node):
    if isinstance(node, str):
        yield node
    elif isinstance(node, dict):
        yield from layout_panels(node["first"])
        yield from layout_panels(node["second"])


check(sorted(layout_panels(fox["layout"])) == sorted(panels), "Foxglove: layout and panels differ")


def strings(node):
    if isinstance(node, str):
        yield node
    elif isinstance(node, dict):
        for k, v in node.items():
            yield k
            yield from strings(v)
    elif isinstance(node, list):
        for v in node:
            yield from strings(v)


for s in strings(fox["configById"]):
    if s.startswith("/"):
        check(s.split(".")[0] in known_topics, f"Foxglove names topic {s}, which is none of the code's")

# -- launch file -------------------------------------------------------------------------------
launch_file = os.path.join(share, "launch", "voxtrav.launch.py")
r = subprocess.run(["/usr/bin/python3", "-m", "py_compile", launch_file], capture_output=True, text=True)
check(r.returncode == 0, f"py_compile {launch_file}: {r.stderr}")


def install_launch_stubs():
    """Stand-ins for the parts of ROS 2's `launch` package the file uses, recording their arguments."""
    def record(name, fields):
        def init(self, *args, **kwargs):
            for f, a in zip(fields, args):
                kwargs[f] = a
            self.__dict__.update(kwargs)
        return type(name, (), {"__init__": init})

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context.launch_configurations[self.name]

    modules = {
        "launch": {"LaunchDescription": record("LaunchDescription", ["entities"])},
        "launch.actions": {"DeclareLaunchArgument": record("DeclareLaunchArgument", ["name"]),
                           "ExecuteProcess": record("ExecuteProcess", []),
                           "OpaqueFunction": record("OpaqueFunction", [])},
        "launch.conditions": {"IfCondition": record("IfCondition", ["predicate_expression"])},
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
    }
    for name, attrs in modules.items():
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        sys.modules[name] = m


def load_launch():
    spec = importlib.util.spec_from_file_location("voxtrav_launch", launch_file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module, module.generate_launch_description()


install_launch_stubs()
module, ld = load_launch()
declared = {e.name: e for e in ld.entities if type(e).__name__ == "DeclareLaunchArgument"}
check(list(declared) == ["config", "model", "voxtrav", "rviz"], f"launch arguments {list(declared)}")
package_config = "/etc/voxtrav/voxtrav.yaml"
want_config = package_config if os.path.isfile(package_config) else os.path.join(share, "voxtrav.yaml")
check(declared["config"].default_value == want_config,
      f"config default {declared['config'].default_value}, expected {want_config}")
check(declared["model"].default_value == "", "model default is not ''")
check(declared["voxtrav"].default_value == "voxtrav", "voxtrav default with no <prefix>/bin/voxtrav")
check(declared["rviz"].default_value == "false", "rviz default is not 'false'")
# With an installed daemon next to it, the default is that executable.
os.makedirs(os.path.join(prefix, "bin"))
installed_daemon = os.path.join(prefix, "bin", "voxtrav")
with open(installed_daemon, "w") as f:
    f.write("#!/bin/sh\n")
os.chmod(installed_daemon, 0o755)
_, ld_with_bin = load_launch()
daemon_default = [e for e in ld_with_bin.entities if getattr(e, "name", None) == "voxtrav"][0].default_value
check(daemon_default == installed_daemon, f"voxtrav default {daemon_default}, expected {installed_daemon}")

opaque = [e for e in ld.entities if type(e).__name__ == "OpaqueFunction"]
if check(len(opaque) == 1, "launch: no OpaqueFunction starting the daemon"):
    def started(configs):
        ctx = types.SimpleNamespace(launch_configurations=configs)
        procs = opaque[0].function(ctx)
        check(len(procs) == 1 and type(procs[0]).__name__ == "ExecuteProcess", "launch: not one process")
        return procs[0].cmd

    cmd = started({"config": config, "model": "", "voxtrav": voxtrav, "rviz": "false"})
    check(cmd == [voxtrav, "--config", config], f"daemon command {cmd}")
    cmd = started({"config": config, "model": model, "voxtrav": voxtrav, "rviz": "false"})
    check(cmd == [voxtrav, "--config", config, "--model", model], f"daemon command with a model {cmd}")
    r = subprocess.run(cmd + ["--check-config"], capture_output=True, text=True)
    check(r.returncode == 0, f"{' '.join(cmd)} --check-config failed: {r.stdout}{r.stderr}")
rviz_proc = [e for e in ld.entities if type(e).__name__ == "ExecuteProcess"]
check(len(rviz_proc) == 1 and rviz_proc[0].cmd == ["rviz2", "-d", os.path.join(share, "rviz", "voxtrav.rviz")]
      and rviz_proc[0].condition.predicate_expression.name == "rviz",
      "launch: rviz2 is not started with the installed voxtrav.rviz under rviz:=true")

if failures:
    print("FAIL:\n  " + "\n  ".join(failures))
    sys.exit(1)
print(f"PASS: installed under {share}; RViz and Foxglove views on {names['risk_topic']}, {path_topic}, "
      f"{names['diagnostics_topic']} (frames {names['odom_frame']} / {names['base_frame']}); launch "
      f"file starts '{' '.join(cmd)}'")
