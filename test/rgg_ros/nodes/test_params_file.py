"""config/planner.yaml: every parameter, as the node declares it, loadable with --params-file."""
from pathlib import Path

import yaml

from rgg_ros.interface import topics as itf
from rgg_ros.nodes.params_file import planner_params_yaml
from rgg_ros.nodes.planner_parameters import PARAMETERS, PLANNER_SETTINGS

SHIPPED = Path(__file__).resolve().parents[3] / "config" / "planner.yaml"
PARAMS_FILE_DOMAIN = 188


def test_the_shipped_file_is_the_rendered_one_and_names_every_parameter():
    text = SHIPPED.read_text()
    assert text == planner_params_yaml(), "regenerate: python -m rgg_ros.nodes.params_file > config/planner.yaml"
    given = yaml.safe_load(text)[itf.PLANNER_NODE_NAME]["ros__parameters"]
    for p in PARAMETERS:
        if p.name in PLANNER_SETTINGS:      # left to the bundle's task, written as a comment
            assert p.name not in given and f"# {p.name}: " in text, p.name
        else:
            assert given[p.name] == p.default and type(given[p.name]) is type(p.default), p.name


def test_a_node_started_with_the_file_reads_it_back(tiny_bundle, tmp_path):
    from rcl_interfaces.srv import GetParameters
    from rclpy import create_node

    from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
    from rgg_ros.harness.ros_context import spinning_context
    from rgg_ros.harness.ros_waits import call_service, wait_until_active

    edited = SHIPPED.read_text().replace('bundle: "maze2d-large"', f'bundle: "{tiny_bundle}"')
    edited = edited.replace("    seed: 0", "    seed: 7").replace("    autostart: false", "    autostart: true")
    (tmp_path / "planner.yaml").write_text(edited)
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, {"n_steps": 2}, PARAMS_FILE_DOMAIN,
                          tmp_path / "planner_node.log", params_file=tmp_path / "planner.yaml")
    with spinning_context(PARAMS_FILE_DOMAIN) as ros, planner:
        client = ros.add(create_node("parameter_client", context=ros.context))
        assert wait_until_active(client, itf.PLANNER_NODE_NAME, 60.0, alive=lambda: planner.running), planner.log_tail()
        get = client.create_client(GetParameters, f"/{itf.PLANNER_NODE_NAME}/get_parameters")
        assert get.wait_for_service(timeout_sec=20.0)
        reply = call_service(get, GetParameters.Request(names=["bundle", "seed", "n_steps", "frame_id"]), 20.0)
    bundle, seed, n_steps, frame = reply.values
    assert (bundle.string_value, seed.integer_value, n_steps.integer_value, frame.string_value) == \
        (str(tiny_bundle), 7, 2, "map"), planner.log_tail()
