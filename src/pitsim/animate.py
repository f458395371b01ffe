"""Animations of one run: a top view of both cars, played in time (GIF)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402
from PIL import Image  # noqa: E402

from pitsim.core import interpret  # noqa: E402
from pitsim.core.contact import outline_corners  # noqa: E402
from pitsim.plots import CONTACT_COLOR, PURSUER_COLOR, TARGET_COLOR  # noqa: E402
from pitsim.progress import CasesProgress  # noqa: E402
from pitsim.tables import write_atomic  # noqa: E402

__all__ = ["FOLLOW_WIDTH", "animate_run"]

FOLLOW_WIDTH = 60.0  # [m], the widest view shown whole; wider runs follow the target


def animate_run(result, path: str | Path, frame_interval: float = 0.04, speed: float = 0.5,
                dpi: int = 80, label: str = "", progress: bool = False) -> Path:
    """Write a GIF of the run from just before the steering to the end: both outlines (front
    edges heavy), their CG trails, the contact force and the target's yaw rate.

    frame_interval [s of simulated time per frame]; speed: playback speed (0.5 = half speed);
    label: added to the title (e.g. the case of a study); progress: a bar in frames (a GIF
    of a long run takes minutes).
    """
    s = result.scenario
    t0 = max(0.0, s.steer_start - 0.3)
    times = np.arange(t0, result.time[-1] + 1e-9, frame_interval)
    index = np.minimum(np.searchsorted(result.time, times), len(result.time) - 1)
    cars = ((result.target, result.target_vehicle, TARGET_COLOR),
            (result.pursuer, result.pursuer_vehicle, PURSUER_COLOR))
    shown = result.time >= t0
    xs = np.concatenate([result.target.X[shown], result.pursuer.X[shown]])
    ys = np.concatenate([result.target.Y[shown], result.pursuer.Y[shown]])
    margin = 4.0
    width = xs.max() - xs.min() + 2 * margin
    height = ys.max() - ys.min() + 2 * margin
    # a long run (an ESC study drives 100 m) is followed by a window on the target, so that
    # the cars stay large enough to see
    follow = width > FOLLOW_WIDTH
    if follow:
        width = FOLLOW_WIDTH
    fig, ax = plt.subplots(figsize=(10, float(np.clip(10 * height / width + 1.2, 3.5, 8.0))),
                           layout="constrained")
    ax.set_xlim(xs.min() - margin, xs.min() - margin + width)
    ax.set_ylim(ys.min() - margin, ys.max() + margin)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("X along the road [m]")
    ax.set_ylabel("Y [m]")
    ax.grid(alpha=0.3)
    bodies, fronts, trails = [], [], []
    for _, _, color in cars:
        body = Polygon(np.zeros((4, 2)), closed=True, fc=color, alpha=0.35, ec=color, lw=1.5)
        ax.add_patch(body)
        bodies.append(body)
        fronts.append(ax.plot([], [], color=color, lw=4, solid_capstyle="butt")[0])
        trails.append(ax.plot([], [], color=color, lw=1, ls="--")[0])
    text = ax.text(0.01, 0.98, "", transform=ax.transAxes, va="top", family="monospace",
                   fontsize=9)
    title = (f"PIT at {s.speed / 0.44704:.0f} mph{', ' + label if label else ''}: target (blue) "
             f"struck by the pursuer (red); {speed:g}x speed")
    ax.set_title(title, fontsize=10)

    def draw(frame):
        i = index[frame]
        for (track, vehicle, _), body, front, trail in zip(cars, bodies, fronts, trails,
                                                           strict=True):
            corners = interpret.call(outline_corners, track.X[i], track.Y[i], track.heading[i],
                                     vehicle.a + vehicle.front_overhang,
                                     vehicle.b + vehicle.rear_overhang, vehicle.half_width)
            body.set_xy(corners)
            front.set_data(corners[[3, 0], 0], corners[[3, 0], 1])
            trail.set_data(track.X[shown & (result.time <= result.time[i])],
                           track.Y[shown & (result.time <= result.time[i])])
        if follow:
            left = float(np.clip(result.target.X[i] - 0.5 * width, xs.min() - margin,
                                 xs.max() + margin - width))
            ax.set_xlim(left, left + width)
        force = result.contact_force[i]
        for body in bodies:
            body.set_edgecolor(CONTACT_COLOR if force > 0 else body.get_facecolor()[:3])
        text.set_text(f"t = {result.time[i]:5.2f} s\n"
                      f"target yaw rate {np.degrees(result.target.yaw_rate[i]):7.1f} deg/s\n"
                      f"contact force   {force / 1000:7.1f} kN")
        return [*bodies, *fronts, *trails, text]

    path = Path(path)
    fig.set_dpi(dpi)
    draw(0)
    fig.canvas.draw()  # the layout, once: the frames keep it (matplotlib's animation writer
    fig.set_layout_engine("none")  # redid it and drew each frame three times: 5x the time)
    frames = []
    with CasesProgress(len(times), 0, progress, unit=f"frames of {path.name}") as bar:
        for frame in range(len(times)):
            draw(frame)
            fig.canvas.draw()
            frames.append(Image.frombuffer("RGBA", fig.canvas.get_width_height(),
                                           fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
                          .copy())
            bar.advance(1)
    plt.close(fig)
    duration = int(1000 / max(1, round(speed / frame_interval)))  # [ms] per frame
    write_atomic(path, lambda tmp: frames[0].save(tmp, format="GIF", save_all=True,
                                                  append_images=frames[1:],
                                                  duration=duration, loop=0))
    return path
