"""The fleet's ROS-free rules: mission model, dispatch core, traffic, ETA, allocation, report.

What it is: the decisions of the fleet as plain Python, tested without a ROS graph or a clock:
:mod:`~fleet.core.mission` (schema, loading, validation), :mod:`~fleet.core.dispatch` (events in,
actions out), :mod:`~fleet.core.traffic`, :mod:`~fleet.core.eta` and :mod:`~fleet.core.eta_cache`
(the controller rollout), :mod:`~fleet.core.allocation`, :mod:`~fleet.core.rules`,
:mod:`~fleet.core.states`, :mod:`~fleet.core.contacts`, :mod:`~fleet.core.report` and
:mod:`~fleet.core.tasklog`.

What it may import: the standard library, numpy, scipy, pydantic, PyYAML, the ROS-free modules of
``group_gp2`` (``controller``) and ``sim_drake`` (``robot_model``, ``rosbot``, ``contact``), and
``fleet.core`` itself. Never rclpy, rosidl, a ROS message / service / action package (``*_msgs``,
``*_interfaces``, ``X.msg``), nor ``fleet.outputs``, ``fleet.ros``, ``fleet.commands`` or
``fleet.cli``, not even inside a function (``fleet/test/test_fleet_layers.py``).
"""
