"""The live viewer: form finding in the browser (``funicular live``).

A :class:`LiveApp` serves a :class:`~funicular.session.Session` through viser
(install the ``live`` extra): springs coloured by force, supports you drag
with a gizmo, clicks that select particles and springs, and global controls.

- :mod:`~funicular.live.app`: the server's life cycle (:class:`LiveApp`);
- :mod:`~funicular.live.access`: who may connect, and model strings made safe
  for the page;
- :mod:`~funicular.live.publish`: the thread that draws the newest frame;
- :mod:`~funicular.live.selection`: selection, click picking, the gizmo;
- :mod:`~funicular.live.files`: open, download, save, export;
- :mod:`~funicular.live.panels`: one module per GUI folder;
- :mod:`~funicular.live.scene`: the array work it draws with (no viser).
"""

from .scene import (
    COMPRESSION_COLOR,
    SLACK_COLOR,
    TENSION_COLOR,
    camera_framing,
    pick_particle,
    pick_spring,
    springs_colors,
)

__all__ = [
    "LiveApp",
    "COMPRESSION_COLOR",
    "SLACK_COLOR",
    "TENSION_COLOR",
    "camera_framing",
    "pick_particle",
    "pick_spring",
    "springs_colors",
]


def __getattr__(name: str):
    if name == "LiveApp":  # viser is imported only when a viewer is made
        from .app import LiveApp

        return LiveApp
    raise AttributeError(name)
