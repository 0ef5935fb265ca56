"""The fleet's ROS side: rclpy nodes, the adapter of the core, processes and the DDS domain.

What it is: :mod:`~fleet.ros.adapter` (``FleetNode``: the dispatch core against the robots' GP2
servers), :mod:`~fleet.ros.runner` (``fleet run``'s node), :mod:`~fleet.ros.serve` (``fleet
serve``'s node), :mod:`~fleet.ros.markers` (``/fleet/markers``), :mod:`~fleet.ros.live` (the
Foxglove live view), :mod:`~fleet.ros.contact_topics` (the sim's contact topics),
:mod:`~fleet.ros.recorder` (``python -m fleet.ros.recorder``, the run's bag),
:mod:`~fleet.ros.servers` (``python -m fleet.ros.servers``, a GP2 server host),
:mod:`~fleet.ros.hosted_server` (``HostedServer``, the GP2 server as hosts run it),
:mod:`~fleet.ros.bringup` (sim, servers and recorder as child processes) and
:mod:`~fleet.ros.domain` (one fleet per ROS domain).

What it may import: rclpy, ROS message / service / action packages, ``group_gp2``, ``sim_drake``,
:mod:`fleet.core`, :mod:`fleet.outputs` and ``fleet.ros`` itself; not ``fleet.commands`` or
``fleet.cli`` (the command line sits on top of this layer).
"""
