"""The world: the simulation's ground truth (``truth``), what each robot observes of it
(``observer``) and the planner's only window on it, the ``View`` (``view``)."""
