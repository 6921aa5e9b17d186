"""Recorded motion: frames to ``.npz`` and back, and animations (GIF, MP4) with matplotlib.

The frames file (``funicular-frames`` version 1) is a NumPy ``.npz`` archive::

    format        "funicular-frames"      version   1
    times         (k,)   float            seconds
    positions     (k, n, 3) float
    springs_ends  (m, 2) int              fixed     (n, 3) bool
    name          str

GIFs use matplotlib's Pillow writer (always available with matplotlib);
MP4 needs the ``ffmpeg`` program (Debian package ``ffmpeg``).

Examples
--------
>>> import io, numpy as np
>>> from funicular.examples import chain
>>> from funicular.solvers.dynamics import Frames
>>> m = chain(3)
>>> f = Frames(np.array([0.0, 0.5]), np.stack([m.positions, m.positions]))
>>> frames_bytes(f, m)[:2]
b'PK'
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError
from ..model import Model, atomic_output, write_text_atomic
from ..solvers.dynamics import Frames

__all__ = [
    "FRAMES_FORMAT",
    "frames_bytes",
    "write_frames",
    "read_frames",
    "mp4_available",
    "render_animation",
]

FRAMES_FORMAT, FRAMES_VERSION = "funicular-frames", 1


def frames_bytes(frames: Frames, model: Model) -> bytes:
    """The frames file of ``frames`` recorded on ``model``, as bytes."""
    times = np.asarray(frames.times, float)
    positions = np.asarray(frames.positions, float)
    if positions.ndim != 3 or positions.shape[1:] != (model.n_particles, 3):
        raise ModelError(
            f"frames hold positions of shape {positions.shape}; the model has "
            f"{model.n_particles} particles"
        )
    if len(times) != len(positions):
        raise ModelError(f"{len(times)} times for {len(positions)} frames")
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        format=np.array(FRAMES_FORMAT),
        version=np.array(FRAMES_VERSION),
        times=times,
        positions=positions,
        springs_ends=np.asarray(model.springs_ends, np.int64),
        fixed=np.asarray(model.fixed, bool),
        name=np.array(model.name),
    )
    return buffer.getvalue()


def write_frames(path: str | os.PathLike, frames: Frames, model: Model) -> None:
    """Write the frames file atomically (temporary file, then rename)."""
    write_text_atomic(path, frames_bytes(frames, model))


def read_frames(path: str | os.PathLike) -> tuple[Frames, dict[str, Any]]:
    """Read a frames file: its :class:`Frames` and a dict of springs_ends, fixed and name."""
    try:
        with np.load(path, allow_pickle=False) as data:
            content = {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ModelError(f"cannot read frames file {str(path)!r}: {exc}") from None
    if str(content.get("format", "")) != FRAMES_FORMAT:
        raise ModelError(f"{path}: 'format' must be {FRAMES_FORMAT!r}")
    if int(content.get("version", -1)) != FRAMES_VERSION:
        raise ModelError(f"{path}: unsupported frames file version {content.get('version')!r}")
    for key in ("times", "positions", "springs_ends", "fixed"):
        if key not in content:
            raise ModelError(f"{path}: the frames file has no {key!r}")
    frames = Frames(content["times"], content["positions"])
    extra = {
        "springs_ends": content["springs_ends"],
        "fixed": content["fixed"],
        "name": str(content.get("name", "")),
    }
    return frames, extra


def mp4_available() -> bool:
    """True when matplotlib finds the ``ffmpeg`` program."""
    from matplotlib import animation

    return bool(animation.writers.is_available("ffmpeg"))


def render_animation(
    path: str | os.PathLike,
    model: Model,
    frames: Frames,
    *,
    fps: float = 15.0,
    max_frames: int = 120,
    dpi: int = 80,
    view: tuple[float, float] = (20.0, -60.0),
) -> int:
    """Render the frames as an animated GIF (``.gif``) or MP4 (``.mp4``); return frames drawn.

    The springs are drawn as lines in 3-D, supports as black squares, the
    time in the title; at most ``max_frames`` evenly spaced frames are drawn.
    The file appears only when complete.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ModelError(f"an animation file must end in .gif or .mp4, got {str(path)!r}")
    if suffix == ".mp4" and not mp4_available():
        raise ModelError(
            "writing MP4 needs the ffmpeg program (Debian: apt-get install ffmpeg); "
            "write a .gif instead"
        )
    positions = np.asarray(frames.positions, float)
    times = np.asarray(frames.times, float)
    if len(positions) == 0:
        raise ModelError("there are no frames to animate")
    if positions.shape[1:] != (model.n_particles, 3):
        raise ModelError(
            f"frames hold {positions.shape[1]} particles; the model has {model.n_particles}"
        )
    if isinstance(max_frames, bool) or int(max_frames) < 1:
        raise ModelError(f"max_frames must be >= 1, got {max_frames!r}")
    pick = np.unique(
        np.linspace(0, len(positions) - 1, min(len(positions), int(max_frames))).round()
    )
    pick = pick.astype(int)
    ends = model.springs_ends
    supports = model.fixed.any(axis=1)

    lo = positions.min(axis=(0, 1))
    hi = positions.max(axis=(0, 1))
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo)) or 1.0

    fig = plt.figure(figsize=(6, 4.5))
    ax = fig.add_subplot(projection="3d")
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.view_init(elev=view[0], azim=view[1])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    lines = Line3DCollection(positions[0][ends], colors="tab:blue", linewidths=0.8)
    ax.add_collection(lines)
    marks = ax.scatter(*positions[0][supports].T, color="black", marker="s", s=12)
    title = ax.set_title("")

    def draw(k: int):
        x = positions[pick[k]]
        lines.set_segments(x[ends])
        marks._offsets3d = tuple(x[supports].T)
        title.set_text(f"{model.name}  t = {times[pick[k]]:.2f} s")
        return lines, marks, title

    anim = animation.FuncAnimation(fig, draw, frames=len(pick), blit=False)
    writer = (
        animation.PillowWriter(fps=fps) if suffix == ".gif" else animation.FFMpegWriter(fps=fps)
    )
    try:
        with atomic_output(path, suffix=suffix) as tmp:
            anim.save(tmp, writer=writer, dpi=dpi)
    finally:
        plt.close(fig)
    return len(pick)
