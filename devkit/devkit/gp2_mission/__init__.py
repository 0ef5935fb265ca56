"""The GP2 mission on the headless Drake sim, recorded and analysed (``make demo``, tests, bench).

One concept per module:

- :mod:`~devkit.gp2_mission.package_files`: the launch file and ``goals.yaml`` of the installed
  ``group_gp2`` (ament index) and what they declare;
- :mod:`~devkit.gp2_mission.records`: what one run recorded (:class:`MissionRecord`), read from
  the run's bag ``run.mcap``;
- :mod:`~devkit.gp2_mission.harness`: :func:`run_mission` (sim, server, client and the recorder
  ``fleet.ros.recorder`` as processes) and :func:`isolated_env`;
- :mod:`~devkit.gp2_mission.analysis`: per-goal numbers of a record (ROS-free);
- :mod:`~devkit.gp2_mission.outputs`: ``report.json`` and the PNG plot.
"""
