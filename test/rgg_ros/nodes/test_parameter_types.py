"""planner_node takes an integer for a double and refuses other types with a reason, at start-up
(``--ros-args``, parameter_overrides) and at runtime (the set_parameters service) alike."""
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy import create_node
from rclpy.parameter import Parameter

from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import call_service, wait_until_active
from rgg_ros.interface import topics as itf

ROS_ARGS_DOMAIN, OVERRIDES_DOMAIN = 185, 186
FAST = {"sampler": "ddim", "n_steps": 2}
STARTUP_S, CALL_S = 60.0, 30.0


def msg(name, **value):
    """A parameter message: ``msg("alpha", integer_value=1)``, or no value (not set)."""
    kinds = {"integer_value": ParameterType.PARAMETER_INTEGER, "double_value": ParameterType.PARAMETER_DOUBLE,
             "string_value": ParameterType.PARAMETER_STRING, "bool_value": ParameterType.PARAMETER_BOOL}
    kind = next((kinds[k] for k in value), ParameterType.PARAMETER_NOT_SET)
    return ParameterMsg(name=name, value=ParameterValue(type=kind, **value))


def test_ros_args_ints_for_doubles_start_the_node_and_runtime_sets_are_checked(tiny_bundle, tmp_path):
    # The launcher writes an int as "1": ROS reads it as an integer parameter.
    params = {"bundle": str(tiny_bundle), **FAST, "alpha": 1, "gap_threshold": 2}
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, params, ROS_ARGS_DOMAIN, tmp_path / "planner.log")
    with spinning_context(ROS_ARGS_DOMAIN) as ros, planner:
        client = ros.add(create_node("parameter_client", context=ros.context))
        assert wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_S, alive=lambda: planner.running), planner.log_tail()
        setter = client.create_client(SetParameters, f"/{itf.PLANNER_NODE_NAME}/set_parameters")
        getter = client.create_client(GetParameters, f"/{itf.PLANNER_NODE_NAME}/get_parameters")
        assert setter.wait_for_service(timeout_sec=CALL_S) and getter.wait_for_service(timeout_sec=CALL_S)
        sets = [msg("gap_threshold", integer_value=3), msg("n_samples", string_value="eight"),
                msg("max_state_age_s"), msg("no_such_parameter", integer_value=1), msg("alpha", integer_value=2)]
        response = call_service(setter, SetParameters.Request(parameters=sets), CALL_S)
        assert response is not None, planner.log_tail()
        ok, wrong_type, unset, unknown, configure_time = response.results
        assert ok.successful, ok.reason
        assert not wrong_type.successful and "n_samples must be of type integer, got string 'eight'" in wrong_type.reason
        assert not unset.successful and "must be of type double, got not set" in unset.reason
        assert not unknown.successful
        assert not configure_time.successful and "read when the node is configured" in configure_time.reason
        values = call_service(getter, GetParameters.Request(names=["gap_threshold", "alpha"]), CALL_S).values
        assert (values[0].type, values[0].double_value) == (ParameterType.PARAMETER_DOUBLE, 3.0)   # stored as declared
        assert planner.running, planner.log_tail()


def test_overrides_of_another_type_leave_the_node_unconfigured_and_locked_parameters_stay(tiny_bundle):
    from rgg_ros.nodes.planner_node import PlannerNode

    def node(**params):
        return PlannerNode(context=ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in {"bundle": str(tiny_bundle), **FAST, **params}.items()])

    with spinning_context(OVERRIDES_DOMAIN) as ros:
        for params, active in (({"alpha": 1, "beta": 0}, True), ({"n_steps": "two"}, False),
                               ({"torch_threads": "many"}, False)):
            n = node(**params)
            try:
                assert n.autostart() is active, params
                assert n.get_parameter("alpha").value == float(params.get("alpha", n.get_parameter("alpha").value))
            finally:
                n.release()
                n.destroy_node()
        n = node(lock_parameters=True)
        try:
            assert n.autostart()
            n.trigger_deactivate()
            n.trigger_cleanup()
            result = n.set_parameters([Parameter("bundle", value="/somewhere/else")])[0]
            assert not result.successful and "locked" in result.reason
            assert n.set_parameters([Parameter("gap_threshold", value=1)])[0].successful
            assert not n.set_parameters([Parameter("lock_parameters", value=False)])[0].successful   # read-only
            result = n.set_parameters([Parameter("use_sim_time", value=True)])[0]   # the clock of stamps and ages
            assert not result.successful and "locked" in result.reason and n.get_parameter("use_sim_time").value is False
        finally:
            n.release()
            n.destroy_node()
