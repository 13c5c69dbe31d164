"""The run loop (``loop``: one chase, both robots, iteration by iteration) and the metrics of its
result (``metrics``). The top layer of planner_core: it imports every layer below it."""
