"""An interface package that is missing, or lacks a type, is named with what the node goes without."""
from rgg_ros.interface.optional_interfaces import missing_reason


def test_an_importable_type_has_no_reason():
    assert missing_reason("std_msgs.msg", ("String", "Header"), "nothing") is None


def test_a_missing_package_is_named_with_its_consequence():
    reason = missing_reason("no_such_msgs.action", ("Anything",), "the actions are not served")
    assert reason.startswith("no_such_msgs is not importable")
    assert "the actions are not served" in reason and "scripts/build_interfaces.sh" in reason


def test_a_package_without_the_type_counts_as_missing():
    reason = missing_reason("std_msgs.msg", ("NoSuchType",), "x")
    assert reason and "NoSuchType" in reason
