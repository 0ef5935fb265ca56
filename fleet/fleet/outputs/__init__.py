"""What a fleet run leaves behind or shows, ROS-free: bag reader, plot, tables, scene, metrics.

What it is: :mod:`~fleet.outputs.bag` (reads ``run.mcap`` with mcap's readers, no rclpy),
:mod:`~fleet.outputs.plot` (PNG of paths and goals), :mod:`~fleet.outputs.view` (rich tables),
:mod:`~fleet.outputs.scene` (the live scene as plain shapes; :mod:`fleet.ros.markers` turns them
into messages), :mod:`~fleet.outputs.msgdef` (the bag's ``ros2msg`` schema text, from ``.msg``
files) and :mod:`~fleet.outputs.benchmetrics` (the fleet benchmark's numbers).

What it may import: what :mod:`fleet.core` may, plus matplotlib, rich, mcap and mcap_ros2 (pure
Python), ``fleet.core`` and ``fleet.outputs`` itself. Never rclpy, rosidl, a ROS message /
service / action package, nor ``fleet.ros``, ``fleet.commands`` or ``fleet.cli``, not even inside
a function (``fleet/test/test_fleet_layers.py``).
"""
