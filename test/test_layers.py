"""The layering rules, read from the sources' import statements."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The pure core: diffusion, guidance, methods, the planner and its config, bundles.
CORE = ["rgg_ros/diffusion", "rgg_ros/guidance", "rgg_ros/methods", "rgg_ros/planner.py", "rgg_ros/planner_config.py",
        "rgg_ros/bundle.py", "rgg_ros/rejection.py", "rgg_ros/diffuser_model.py", "rgg_ros/model_config.py"]
# Take a domain; never a map or a simulator
DOMAIN_USERS = CORE + ["rgg_ros/evaluation/episodes.py", "rgg_ros/nodes", "rgg_ros/interface", "rgg_ros/harness",
                       "rgg_ros/cli/demo_cmd.py"]


def imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def files(*parts: str):
    for part in parts:
        p = ROOT / part
        yield from ([p] if p.is_file() else sorted(p.rglob("*.py")))


def offenders(parts, banned) -> dict:
    out = {}
    for f in files(*parts):
        bad = {m for m in imports(f) if any(m == b or m.startswith(b + ".") for b in banned)}
        if bad:
            out[str(f.relative_to(ROOT))] = sorted(bad)
    return out


def test_the_core_imports_neither_ros_nor_the_simulators():
    assert offenders(CORE, ("rclpy", "sim_bridge", "mujoco", "gymnasium", "pybullet", "rgg_ros.nodes")) == {}


def test_planner_evaluation_and_nodes_never_import_a_maze():
    assert offenders(DOMAIN_USERS, ("sim_bridge.envs", "rgg_ros.domains.maze2d")) == {}


def test_the_simulator_side_depends_on_the_public_interface_only():
    found = {}
    for f in files("sim_bridge"):
        ours = {m for m in imports(f) if m.startswith("rgg_ros")}
        bad = {m for m in ours if not (m == "rgg_ros.interface" or m.startswith("rgg_ros.interface."))}
        if bad:
            found[str(f.relative_to(ROOT))] = sorted(bad)
    assert found == {}


def test_the_product_never_imports_research():
    product = [p for p in ("rgg_ros/cli", "rgg_ros/evaluation", "rgg_ros/nodes", "rgg_ros/bench", "rgg_ros/methods")]
    found = offenders(product, ("rgg_ros.research",))
    found.pop("rgg_ros/cli/main.py", None)   # registers the research group, imported lazily
    assert found == {}
