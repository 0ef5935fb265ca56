"""The built fleet_interfaces types have exactly the fields issue 22 specifies."""

from fleet_interfaces.action import DispatchTask
from fleet_interfaces.msg import Stop


def test_stop_fields() -> None:
    """A stop: pose and tolerances, all float64."""
    assert Stop.get_fields_and_field_types() == {
        "x": "double", "y": "double", "final_heading": "double",
        "goal_tolerance": "double", "yaw_tolerance": "double",
    }  # fmt: skip


def test_dispatch_task_goal_feedback_result() -> None:
    """Goal, feedback and result of /fleet/dispatch_task."""
    assert DispatchTask.Goal.get_fields_and_field_types() == {
        "stops": "sequence<fleet_interfaces/Stop>", "robot": "string", "priority": "int32",
        "earliest_start": "double", "deadline": "double",
    }  # fmt: skip
    assert DispatchTask.Feedback.get_fields_and_field_types() == {
        "state": "string", "robot": "string", "stop_index": "uint32", "eta": "double",
        "at_risk": "boolean", "current_pose": "geometry_msgs/Pose",
    }  # fmt: skip
    assert DispatchTask.Result.get_fields_and_field_types() == {
        "success": "boolean", "outcome": "string", "robot": "string",
        "stop_distance": "sequence<double>", "stop_elapsed": "sequence<double>",
        "message": "string",
    }  # fmt: skip
