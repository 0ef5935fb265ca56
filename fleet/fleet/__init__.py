"""Fleet layer of the GP2 stack: YAML missions for many robots, dispatcher, runner and bring-up.

The subpackages are layers; a module may import its own layer and the layers listed before it:

- :mod:`fleet.core`: the ROS-free rules (mission model, dispatch, traffic, ETA, allocation,
  report, states). No rclpy, no ROS message package.
- :mod:`fleet.outputs`: what a run leaves behind or shows (bag reader, plot, tables, scene
  shapes, message definitions, benchmark metrics). ROS-free like the core; may import it.
- :mod:`fleet.http`: the operator's HTTP API and web dashboard of ``fleet serve --http``
  (FastAPI, the event stream, static files). ROS-free; may import the two above. It reaches the
  serve node only through :mod:`fleet.ros.http_bridge`.
- :mod:`fleet.ros`: the rclpy side (nodes, the adapter of the core, the recorder, servers host,
  bring-up, domain check, markers, live view). May import rclpy, ROS messages and both above.
- :mod:`fleet.cli` and :mod:`fleet.commands`: the ``fleet`` command; may import every layer,
  rclpy only inside the commands that need it (``fleet --help`` and ``fleet validate`` load no ROS).

``fleet/test/test_fleet_layers.py`` checks the rules of the three ROS-free layers.
"""
