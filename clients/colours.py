"""The Okabe–Ito colours of every picture (``clients.render``, the HTML replay, the viewer's
legend), in their own module so both renderers import them without importing each other."""

from __future__ import annotations

COLOURS: dict[str, str] = {
    "target": "#0072B2",  # blue, the paper's Robot 1
    "chaser": "#D55E00",  # vermillion, the paper's red Robot 2
    "goal": "#CC79A7",  # reddish purple, the paper's purple goal
    "dynamic": "#009E73",  # bluish green
    "static": "#333333",  # the paper's black, a shade lighter so its outline stays visible
    "capture": "#000000",
    "room": "#000000",
}
