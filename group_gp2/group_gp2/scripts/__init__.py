"""Entry points of the ``navigate_to_goal_server`` and ``navigate_to_goal_client`` executables."""
