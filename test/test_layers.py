"""The layering rules, read from the sources' import statements."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The pure core: diffusion, guidance, methods, the planner and its config, bundles.
CORE = ["rgg_ros/diffusion", "rgg_ros/guidance", "rgg_ros/methods", "rgg_ros/planner.py", "rgg_ros/planner_config.py",
        "rgg_ros/bundle.py", "rgg_ros/rejection.py", "rgg_ros/diffuser_model.py", "rgg_ros/model_config.py"]
# Take a domain; never a map or a simulator
DOMAIN_USERS = CORE + ["rgg_ros/evaluation/episodes.py", "rgg_ros/nodes", "rgg_ros/interface", "rgg_ros/harness",
                       "rgg_ros/fuzz",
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
    assert offenders(DOMAIN_USERS, ("sim_bridge.envs", "rgg_ros.domains.maze2d", "rgg_ros.tasks.maze_maps",
                                    "rgg_ros.tasks.maze_geometry")) == {}


def test_the_simulator_side_depends_on_the_public_interface_and_the_task_specs_only():
    found = {}
    for f in files("sim_bridge"):
        ours = {m for m in imports(f) if m.startswith("rgg_ros")}
        bad = {m for m in ours if not any(m == b or m.startswith(b + ".") for b in ("rgg_ros.interface", "rgg_ros.tasks"))}
        if bad:
            found[str(f.relative_to(ROOT))] = sorted(bad)
    assert found == {}


def test_the_product_never_imports_research():
    product = [p for p in ("rgg_ros/cli", "rgg_ros/evaluation", "rgg_ros/nodes", "rgg_ros/bench", "rgg_ros/methods")]
    found = offenders(product, ("rgg_ros.research",))
    found.pop("rgg_ros/cli/main.py", None)   # registers the research group, imported lazily
    assert found == {}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (at any depth of the file: lazy imports count)."""
    paths = {module_name(p): p for p in files("rgg_ros", "sim_bridge")}
    graph = {}
    for name, path in paths.items():
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                # ``from pkg import mod`` imports the module where one has that name
                targets = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in paths else node.module
                           for a in node.names]
            edges |= {t for t in targets if t in paths and t != name}
        graph[name] = edges
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_loops():
    assert cycles(import_graph()) == []


def test_the_loop_finder_finds_a_loop():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_nothing_below_the_factory_imports_it():
    below = CORE + ["rgg_ros/domains", "rgg_ros/training"]
    assert offenders(below, ("rgg_ros.planner_factory",)) == {}
    # the planner is above the methods: no method builds a planner
    assert offenders(["rgg_ros/methods", "rgg_ros/guidance", "rgg_ros/diffusion"], ("rgg_ros.planner",)) == {}


def test_the_product_names_research_nowhere_not_even_by_string():
    found = {}
    for f in files("rgg_ros", "sim_bridge"):
        rel = str(f.relative_to(ROOT))
        if rel.startswith("rgg_ros/research/") or rel == "rgg_ros/cli/main.py":
            continue
        strings = [n.value for n in ast.walk(ast.parse(f.read_text())) if isinstance(n, ast.Constant)
                   and isinstance(n.value, str) and "rgg_ros.research" in n.value and not n.value.startswith(" ")]
        if strings and not all("\n" in s or " " in s for s in strings):   # docstrings may speak of it
            found[rel] = strings
    assert found == {}


def test_the_domains_know_no_method_no_training_and_no_planner():
    assert offenders(["rgg_ros/domains"], ("rgg_ros.methods", "rgg_ros.training", "rgg_ros.research", "rgg_ros.planner",
                                           "rgg_ros.planner_factory", "rgg_ros.cli", "rgg_ros.nodes")) == {}


def test_the_task_specs_stand_on_numpy_alone():
    found = {}
    for f in files("rgg_ros/tasks"):
        bad = {m for m in imports(f) if m.split(".")[0] not in ("numpy", "__future__", "dataclasses", "math", "typing",
                                                                "collections", "functools")
               and not m.startswith("rgg_ros.tasks")}
        if bad:
            found[str(f.relative_to(ROOT))] = sorted(bad)
    assert found == {}


def test_building_every_domain_loads_no_simulator_and_no_ros():
    """What runs, not only what is written: the domains (and the planner) stand apart from sim_bridge,
    so it can be its own package; simulators are imported only when episodes run."""
    import subprocess
    import sys

    code = ("import sys\nfrom rgg_ros.domains import domain_for\nimport rgg_ros.planner_factory\n"
            "for env in ('maze2d-large', 'hopper-medium', 'walker2d-medium-replay', 'kuka-stacking',"
            " 'kuka-stacking-conditional'):\n    domain_for(env)\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'sim_bridge', 'mujoco', 'gymnasium', 'pybullet',"
            " 'rclpy', 'gymnasium_robotics'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
