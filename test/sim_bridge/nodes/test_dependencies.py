"""The simulator side depends on the planner package's public ROS interface and the task specs only."""
import ast
from pathlib import Path

import sim_bridge

ALLOWED = ("rgg_ros.interface", "rgg_ros.tasks")


def imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_sim_bridge_imports_nothing_of_rgg_ros_but_its_interface_and_the_task_specs():
    root = Path(sim_bridge.__file__).parent
    offenders = {f"{path.relative_to(root)}: {name}" for path in root.rglob("*.py")
                 for name in imported_modules(path)
                 if (name == "rgg_ros" or name.startswith("rgg_ros.")) and not
                 any(name == a or name.startswith(a + ".") for a in ALLOWED)}
    assert not offenders, sorted(offenders)
