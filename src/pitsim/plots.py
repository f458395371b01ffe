"""Figures of one run: the top view of both cars and the target's response."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from pitsim.core import interpret  # noqa: E402
from pitsim.core.contact import outline_corners  # noqa: E402
from pitsim.tables import save_figure_atomic  # noqa: E402

__all__ = [
    "CONTACT_COLOR",
    "PURSUER_COLOR",
    "TARGET_COLOR",
    "contact_marks",
    "draw_contacts",
    "mark_contacts",
    "outline_at",
    "plot_states",
    "plot_trajectory",
    "save_figure",
]


def save_figure(fig, out: Path, name: str, dpi: int = 130) -> list[Path]:
    """Write a figure as out/name.png and out/name.svg (each atomically), tightly cropped;
    close it."""
    paths = []
    for suffix in ("png", "svg"):
        paths.append(save_figure_atomic(fig, Path(out) / f"{name}.{suffix}", dpi=dpi,
                                        bbox_inches="tight"))
    plt.close(fig)
    return paths


TARGET_COLOR = "#1f5fa8"
PURSUER_COLOR = "#c0392b"
CONTACT_COLOR = "#f39c12"


def outline_at(track, vehicle, i) -> np.ndarray:
    """The 4 x 2 corners of a car's body outline [m, road frame] at sample ``i`` of its track."""
    return interpret.call(outline_corners, track.X[i], track.Y[i], track.heading[i],
                          vehicle.a + vehicle.front_overhang, vehicle.b + vehicle.rear_overhang,
                          vehicle.half_width)


def contact_marks(result) -> list[tuple[float, float]]:
    """Global position [m] of each contact point on the target, at its contact time."""
    marks = []
    for c in result.contacts:
        i = min(int(np.searchsorted(result.time, c.time)), len(result.time) - 1)
        c1, s1 = np.cos(result.target.heading[i]), np.sin(result.target.heading[i])
        marks.append((float(result.target.X[i] + c1 * c.target_point_x - s1 * c.target_point_y),
                      float(result.target.Y[i] + s1 * c.target_point_x + c1 * c.target_point_y)))
    return marks


def mark_contacts(ax, contacts, color, label: str | None = None) -> None:
    """A vertical line at the start of every contact on a time axis: solid for the collision
    model's, dashed for the compliant ones."""
    for n, c in enumerate(contacts):
        ax.axvline(c.time, color=color, lw=1.0, alpha=0.8,
                   ls="-" if c.model == "collision_model" else "--",
                   label=label if n == 0 else None)


def _contact_windows(result):
    return [(c.time, c.time + c.duration) for c in result.contacts]


def draw_contacts(ax, result) -> None:
    """Every contact on the top view at its point on the target, numbered in time order
    (star: the collision model's first contact, diamonds: the compliant ones)."""
    labelled = set()
    marks = zip(contact_marks(result), result.contacts, strict=True)
    for number, ((X, Y), c) in enumerate(marks, start=1):
        collision = c.model == "collision_model"
        label = "contact (collision model)" if collision else "contact (compliant)"
        ax.plot(X, Y, marker="*" if collision else "D", ms=16 if collision else 9,
                color=CONTACT_COLOR, mec="k", zorder=5,
                label=None if label in labelled else label)
        labelled.add(label)
        ax.annotate(f"{number}", (X, Y), xytext=(6, 6), textcoords="offset points",
                    fontsize=9, weight="bold")


def plot_trajectory(result, path: str | Path, interval: float | None = None) -> Path:
    """Top view: both cars' outlines at intervals from just before steering to the end,
    their CG paths, and every contact, numbered (star: the collision model's first contact,
    diamonds: the compliant ones)."""
    s = result.scenario
    t0 = max(0.0, s.steer_start - 0.4)
    shown = result.time >= t0
    length = result.target_vehicle.a + result.target_vehicle.b + \
        result.target_vehicle.front_overhang + result.target_vehicle.rear_overhang
    interval = interval or max(0.1, 1.4 * length / s.speed)
    times = np.arange(t0, result.time[-1] + 1e-9, interval)
    xs = np.concatenate([result.target.X[shown], result.pursuer.X[shown]])
    ys = np.concatenate([result.target.Y[shown], result.pursuer.Y[shown]])
    span_x = np.ptp(xs) + 2 * length
    span_y = np.ptp(ys) + 2 * length
    width = 15.0
    height = float(np.clip(0.8 * width * span_y / span_x + 1.0, 3.5, 11.0))
    fig, ax = plt.subplots(figsize=(width, height), layout="constrained")
    for track, vehicle, color, label in (
            (result.target, result.target_vehicle, TARGET_COLOR, "target"),
            (result.pursuer, result.pursuer_vehicle, PURSUER_COLOR, "pursuer")):
        ax.plot(track.X[shown], track.Y[shown], color=color, lw=1.0, ls="--", alpha=0.8,
                label=f"{label} CG path")
        for n, t in enumerate(times):
            i = min(int(np.searchsorted(result.time, t)), len(result.time) - 1)
            alpha = 0.25 + 0.6 * n / max(1, len(times) - 1)
            corners = outline_at(track, vehicle, i)
            ax.add_patch(Polygon(corners, closed=True, fill=False, ec=color, lw=1.2,
                                 alpha=alpha))
            front = corners[[3, 0]]  # front-right to front-left: the bumper, drawn heavy
            ax.plot(front[:, 0], front[:, 1], color=color, lw=3.2, alpha=alpha,
                    solid_capstyle="butt", label=f"{label} (heavy edge: front)" if n == 0
                    else None)
            if track is result.target:
                ax.annotate(f"{t:.1f}s", (track.X[i], track.Y[i]), fontsize=7,
                            color="0.35", ha="center", va="center")
    draw_contacts(ax, result)
    ax.set_aspect("equal")
    ax.set_xlabel("X along the road [m]")
    ax.set_ylabel("Y [m]")
    m = result.metrics
    steering = (f"steering {np.degrees(s.steering_rate):.0f} deg/s"
                if s.pursuer_inputs is None or s.pursuer_inputs.steering_wheel_angle is None
                else "steering by table")
    pursuer = "" if s.pursuer_speed in (None, s.speed) else \
        f" (pursuer {s.pursuer_speed / 0.44704:.0f} mph)"
    ax.set_title(
        f"PIT at {s.speed:.2f} m/s ({s.speed / 0.44704:.0f} mph){pursuer}, clearance "
        f"{s.lateral_clearance:g} m, {steering}, after the hit: {s.pursuer_after_contact}: "
        f"index {np.degrees(m.yaw_rate_index_rad_s):.0f} deg/s, target heading change "
        f"{np.degrees(m.heading_change_rad):.0f} deg, outlines every {interval:.2f} s")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.autoscale_view()
    path = save_figure_atomic(fig, Path(path), dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_states(result, path: str | Path) -> Path:
    """Target yaw rate, lateral velocity, J and the contact force against time."""
    s = result.scenario
    t0 = max(0.0, s.steer_start - 0.4)
    shown = result.time >= t0
    t = result.time[shown]
    panels = (
        (np.degrees(result.target.yaw_rate[shown]), "target yaw rate [deg/s]"),
        (result.target.vy[shown], "target lateral velocity [m/s]"),
        (result.j[shown], "J = |vy| + |W r| [m/s]"),
        (result.contact_force[shown] / 1000.0, "normal contact force [kN]"),
    )
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 9), sharex=True, layout="constrained")
    for ax, (values, label) in zip(axes, panels, strict=True):
        ax.plot(t, values, color=TARGET_COLOR, lw=1.5)
        for n, (a, b) in enumerate(_contact_windows(result)):
            ax.axvspan(a, b, color=CONTACT_COLOR, alpha=0.25, lw=0,
                       label="contact" if n == 0 else None)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].plot(result.contacts[0].time + result.contacts[0].duration,
                 np.degrees(result.metrics.yaw_rate_index_rad_s), "o", color="k",
                 label="index: first collision's post-impact yaw rate")
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Target response (contacts shaded; the first uses the collision model's "
                 "half-sine force profile)", fontsize=10)
    path = save_figure_atomic(fig, Path(path), dpi=130)
    plt.close(fig)
    return path
