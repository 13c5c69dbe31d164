"""The planners selectable as ``planner.algorithm``, their registry (``registry``) and what
several of them share: the intercept aim (``aim``) and the target's predicted motion
(``prediction``)."""
