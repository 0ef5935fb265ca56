"""Fleet layer of the GP2 stack: YAML missions for many robots, dispatcher, runner and bring-up."""
