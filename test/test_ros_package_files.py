"""The files a ROS user gets from the package: launch file, RViz config, package.xml, setup.py's
data_files, each checked against what the code declares."""
import ast
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from rgg_ros.interface import topics as itf

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "launch" / "rgg.launch.py"
RVIZ = ROOT / "rviz" / "rgg.rviz"


def _setup_call() -> ast.Call:
    tree = ast.parse((ROOT / "setup.py").read_text())
    return next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")


def _keyword(call: ast.Call, name: str):
    return next(k.value for k in call.keywords if k.arg == name)


def _data_files() -> list[tuple[str, list[str]]]:
    """setup.py's data_files with the f-strings' {PACKAGE} filled in."""
    out = []
    for entry in _keyword(_setup_call(), "data_files").elts:
        target, files = entry.elts
        text = target.value if isinstance(target, ast.Constant) else "".join(
            "rgg_ros" if isinstance(v, ast.FormattedValue) else v.value for v in target.values)
        out.append((text, [f.value if isinstance(f, ast.Constant) else "resource/rgg_ros" for f in files.elts]))
    return out


def _console_scripts() -> set[str]:
    scripts = _keyword(_setup_call(), "entry_points")
    for key, value in zip(scripts.keys, scripts.values):
        if key.value == "console_scripts":
            return {s.value.split("=")[0].strip() for s in value.elts}
    raise AssertionError("no console_scripts")


def test_data_files_name_files_that_exist_and_install_the_launch_rviz_and_config_files():
    installed = {}
    for target, files in _data_files():
        for f in files:
            assert (ROOT / f).is_file(), f
            installed[f] = target
    assert installed["launch/rgg.launch.py"] == "share/rgg_ros/launch"
    assert installed["rviz/rgg.rviz"] == "share/rgg_ros/rviz"
    assert installed["config/planner.yaml"] == "share/rgg_ros/config"


def _launch_tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text())


def _launch_arguments() -> dict:
    tree = _launch_tree()
    assign = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "ARGUMENTS")
    return ast.literal_eval(assign.value)


def test_the_launch_file_declares_its_arguments_and_starts_the_packages_console_scripts():
    args = _launch_arguments()
    assert {"namespace", "bundle", "env", "autostart"} <= set(args)
    assert args["autostart"][0] == "true"          # a standalone launch walks the planner to active
    nodes = [n for n in ast.walk(_launch_tree()) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "Node"]
    executables = {_keyword(n, "executable").value for n in nodes}
    assert executables == {itf.PLANNER_NODE_NAME, itf.SIM_BRIDGE_NODE_NAME}
    assert executables <= _console_scripts()
    assert all(_keyword(n, "package").id == "PACKAGE" for n in nodes)
    for n in nodes:      # both namespaced by the argument
        ns = _keyword(n, "namespace")
        assert ns.func.id == "arg" and ns.args[0].value == "namespace"


def test_the_launch_file_loads_where_launch_ros_is_installed():
    pytest.importorskip("launch_ros")
    import importlib.util

    spec = importlib.util.spec_from_file_location("rgg_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.generate_launch_description().entities


def _rviz_topics(node, found=None) -> list[str]:
    found = [] if found is None else found
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "Topic":
                found.append(value["Value"] if isinstance(value, dict) else value)
            else:
                _rviz_topics(value, found)
    elif isinstance(node, list):
        for item in node:
            _rviz_topics(item, found)
    return found


def test_the_rviz_config_shows_plan_markers_goal_and_odometry_on_topics_the_interface_has():
    config = yaml.safe_load(RVIZ.read_text())
    manager = config["Visualization Manager"]
    from rgg_ros.nodes.planner_parameters import DEFAULT_FRAME

    assert manager["Global Options"]["Fixed Frame"] == DEFAULT_FRAME == "map"     # the frame plans are in
    classes = {d["Class"] for d in manager["Displays"]}
    assert {"rviz_default_plugins/Path", "rviz_default_plugins/MarkerArray", "rviz_default_plugins/Pose",
            "rviz_default_plugins/Odometry"} <= classes
    namespace = "/" + _launch_arguments()["namespace"][0] + "/"
    names = {t.name for t in vars(itf).values() if isinstance(t, itf.Topic)}
    topics = _rviz_topics(config)
    assert topics
    for topic in topics:
        assert topic.startswith(namespace), topic      # the launch file's default namespace
        assert topic.removeprefix(namespace) in names, topic


def _package() -> ET.Element:
    return ET.parse(ROOT / "package.xml").getroot()


def test_package_xml_has_format_3s_shape_and_non_empty_keys():
    root = _package()
    assert root.tag == "package" and root.get("format") == "3"
    for tag in ("name", "version", "description", "maintainer", "license"):
        assert root.find(tag) is not None and root.find(tag).text.strip(), tag
    assert root.find("name").text == "rgg_ros"
    assert root.find("maintainer").get("email")
    assert root.find("export/build_type").text == "ament_python"
    depends = [e.text for e in root.iter("exec_depend")]
    assert depends and all(d and d.strip() == d and " " not in d for d in depends)
    assert len(depends) == len(set(depends))
    for message_package in ("rosgraph_msgs", "action_msgs", "lifecycle_msgs", "nav2_msgs", "tf2_msgs", "launch_ros"):
        assert message_package in depends, message_package


def _requirement_names() -> list[str]:
    names = []
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            names.append(re.split(r"[\[=<>~! ]", line)[0].lower())
    return names


def test_every_requirement_has_a_rosdep_key_or_is_named_where_none_exists():
    root = _package()
    keys = {e.text for tag in ("exec_depend", "test_depend", "depend") for e in root.iter(tag)}
    comments = " ".join(re.findall(r"<!--(.*?)-->", (ROOT / "package.xml").read_text(), re.S))
    for name in _requirement_names():
        ros = name.removeprefix("ros-jazzy-").replace("-", "_") if name.startswith("ros-jazzy-") else None
        covered = (ros in keys if ros else {f"python3-{name}", f"python3-{name}-pip"} & keys) or \
            re.search(rf"\b{re.escape(name)}\b", comments)
        assert covered, f"{name} (requirements.txt) has no key in package.xml and is not named in a comment"
