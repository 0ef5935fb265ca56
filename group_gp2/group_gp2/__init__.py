"""GP2 navigation: the NavigateToGoal action server, its client and the two-phase controller."""
