"""The ESC-plus-driver study (Figs. 10-13 of the paper): a mild and a severe PIT at 50 mph on
a target with and without ESC, its skilled driver counter-steering after the hit.

Mild and severe differ only in how the pursuer hits (docs/esc.md): the severe PIT is the
paper's nominal one (lateral clearance 0.8 m, 260 deg/s); the mild one starts closer and
steers gently (0.3 m, 120 deg/s), so the pursuer meets the target with less yaw rate and the
target leaves the first collision with about half the yaw rate. Contact at about 14 s, after
straight driving, as in the paper.

After the hit the pursuer brakes away (``pursuer_after_contact = "brake"``: after 0.5 s full
ABS braking, the wheel back to centre), as officers are trained to; the first version of this
study let it release the steering and keep 50 mph, so that it ran into the target again for
seconds (``pursuer="release"`` reproduces it; docs/esc.md compares the two).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from pitsim.config import Scenario  # noqa: E402
from pitsim.core import interpret  # noqa: E402
from pitsim.core.contact import outline_corners  # noqa: E402
from pitsim.core.measures import HIT_WINDOW  # noqa: E402
from pitsim.plots import mark_contacts, save_figure  # noqa: E402
from pitsim.results import cases_dataset  # noqa: E402
from pitsim.simulation import (  # noqa: E402
    Result,
    contact_counts,
    late_recontact_warning,
    simulate,
)
from pitsim.studies import prepare_folder, validity_columns  # noqa: E402
from pitsim.tables import write_json, write_table  # noqa: E402

__all__ = ["PURSUER_DEFAULT", "SEVERITY", "case_summary", "esc_scenario", "esc_study",
           "sideslip", "sine_with_dwell", "sine_with_dwell_test"]


MPH = 0.44704
COMMON = {
    "speed": 50 * MPH,
    "steer_start": 13.45,
    "duration_after_contact": 6.0,
    "target_driver": "skilled",
}
PURSUER_DEFAULT = "brake"
SEVERITY = {
    "mild": {"lateral_clearance": 0.3, "steering_rate": "120 deg/s"},
    "severe": {"lateral_clearance": 0.8, "steering_rate": "260 deg/s"},
}
WHEELS = ("FL", "FR", "RL", "RR")
COLORS = {"on": "#2a9d8f", "off": "#e76f51"}


def esc_scenario(severity: str, esc: str, pursuer: str = PURSUER_DEFAULT,
                 **overrides) -> Scenario:
    """The scenario of one of the four cases (``overrides`` for studies around them)."""
    keys = {**COMMON, **SEVERITY[severity], "target_esc": esc,
            "pursuer_after_contact": pursuer, **overrides}
    return Scenario(**keys)


def sideslip(result: Result, unwrap: bool = False) -> np.ndarray:
    """The target's sideslip angle beta = atan2(vy, vx) [rad]; ``unwrap``: continuous
    through +-180 deg (a car sliding backwards, then on round), for plots."""
    beta = np.arctan2(result.target.vy, result.target.vx)
    return np.unwrap(beta) if unwrap else beta


def case_summary(result: Result) -> dict:
    m = result.metrics
    s = result.scenario
    return {
        "spin_out": m.spin_out,
        "heading_change_rad": m.heading_change_rad,
        "max_heading_change_rad": m.max_heading_change_rad,
        "peak_yaw_rate_rad_s": m.peak_yaw_rate_rad_s,
        "peak_yaw_rate_time_s": m.peak_yaw_rate_time_s,
        "hit_yaw_rate_rad_s": m.hit_yaw_rate_rad_s,
        "peak_sideslip_rad": float(np.max(np.abs(sideslip(result)))),
        "yaw_rate_index_rad_s": m.yaw_rate_index_rad_s,
        "first_contact_time_s": m.first_contact_time_s,
        "peak_brake_pressure_Pa": float(result.brake_pressure.max()),
        **contact_counts(result),
        "late_recontact_warning": late_recontact_warning(result.contacts) or "",
        "contacts": [{"time_s": c.time, "model": c.model, "episode": c.episode,
                      "impulse_N_s": math.hypot(c.impulse_x, c.impulse_y)}
                     for c in result.contacts],
        **validity_columns(m),
        "impact": {
            "speed_m_s": s.speed,
            "lateral_clearance_m": s.lateral_clearance,
            "steering_rate_rad_s": s.steering_rate,
            "restitution": s.restitution,
            "tangential_ratio": s.tangential_ratio,
            "road_friction": s.road_friction,
            "target_impact_offset_m": s.target_impact_offset,
            "pursuer_impact_offset_m": s.pursuer_impact_offset,
            "pursuer_after_contact": s.pursuer_after_contact,
            "pursuer_reaction_delay_s": s.pursuer_reaction_delay,
            "target_driver": s.target_driver,
        },
    }


def _trajectories(results: dict[str, Result], severity: str, number: int, out: Path):
    fig, axes = plt.subplots(2, 1, figsize=(12, 7.0), layout="constrained")
    for ax, esc in zip(axes, ("on", "off"), strict=True):
        r = results[esc]
        t0 = r.metrics.first_contact_time_s - 1.0
        shown = r.time >= t0
        for track, vehicle, color, label in (
                (r.target, r.target_vehicle, COLORS[esc], "target"),
                (r.pursuer, r.pursuer_vehicle, "0.45", "pursuer")):
            ax.plot(track.X[shown], track.Y[shown], color=color, lw=1, ls="--")
            for n, t in enumerate(np.arange(t0, r.time[-1], 0.5)):
                i = min(int(np.searchsorted(r.time, t)), len(r.time) - 1)
                corners = interpret.call(outline_corners, track.X[i], track.Y[i], track.heading[i],
                                         vehicle.a + vehicle.front_overhang,
                                         vehicle.b + vehicle.rear_overhang, vehicle.half_width)
                ax.add_patch(Polygon(corners, closed=True, fill=False, ec=color, lw=1.1))
                ax.plot(corners[[3, 0], 0], corners[[3, 0], 1], color=color, lw=3,
                        label=f"{label} (heavy edge: front)" if n == 0 else None)
        for n, c in enumerate(r.contacts):
            i = min(int(np.searchsorted(r.time, c.time)), len(r.time) - 1)
            X, Y = _global_point(r.target, i, c.target_point_x, c.target_point_y)
            ax.plot(X, Y, marker="*" if c.model == "collision_model" else "D",
                    ms=13 if n == 0 else 8, color="#f39c12", mec="k", zorder=5,
                    label="contacts (star: collision model, diamond: compliant)"
                    if n == 0 else None)
            ax.annotate(f"{n + 1}", (X, Y), xytext=(5, 5), textcoords="offset points",
                        fontsize=8, weight="bold")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_ylabel("Y [m]")
        ax.set_xlabel("X along the road [m]")
        verdict = "spins out" if r.metrics.spin_out else "recovers"
        ax.set_title(f"ESC {esc}: target {verdict} (heading change at the end "
                     f"{math.degrees(r.metrics.heading_change_rad):.0f} deg); "
                     f"{_contacts_text(r)}", fontsize=10)
        ax.legend(fontsize=8, loc="upper left")
        ax.autoscale_view()
    pursuer = results["on"].scenario.pursuer_after_contact
    fig.suptitle(f"Fig. {number}: vehicle trajectories in a {severity} PIT at 50 mph, pursuer "
                 f"after the hit: {pursuer} (outlines every 0.5 s from 1 s before contact)",
                 fontsize=11)
    return save_figure(fig, out, f"fig{number}_{severity}_trajectories")


def _responses(results: dict[str, Result], severity: str, number: int, out: Path):
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), layout="constrained", sharex=True)
    for esc in ("on", "off"):
        r = results[esc]
        color = COLORS[esc]
        label = f"ESC {esc}"
        axes[0, 0].plot(r.time, np.degrees(r.target.yaw_rate), color=color, label=label)
        _mark_hit_and_peak(axes[0, 0], r, color)
        axes[1, 0].plot(r.time, np.degrees(sideslip(r, unwrap=True)), color=color,
                        label=label)
        axes[1, 1].plot(r.time, np.degrees(r.target.steer) * r.target_vehicle.steering_ratio,
                        color=color, label=label)
        if esc == "on":
            for w, ls in zip(range(4), ("-", "--", "-.", ":"), strict=True):
                axes[0, 1].plot(r.time, r.brake_pressure[:, w] / 1e5, ls, color=color,
                                label=f"{WHEELS[w]}")
    t_c = results["on"].metrics.first_contact_time_s
    for ax, label in zip(axes.flat, ("target yaw rate [deg/s]", "brake pressure, ESC on [bar]",
                                     "target sideslip angle (unwrapped) [deg]",
                                     "driver steering-wheel angle [deg]"), strict=True):
        for esc in ("on", "off"):
            mark_contacts(ax, results[esc].contacts, COLORS[esc],
                          f"contacts, ESC {esc}" if ax is axes[0, 0] else None)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_xlim(t_c - 1.0, results["on"].time[-1])
    for ax in axes[-1]:
        ax.set_xlabel("time [s] (vertical lines: contacts; solid: collision model, dashed: "
                      "compliant)")
    pursuer = results["on"].scenario.pursuer_after_contact
    fig.suptitle(f"Fig. {number}: responses of the target in a {severity} PIT at 50 mph, "
                 f"skilled driver, ESC on vs off; pursuer after the hit: {pursuer}; shaded: "
                 f"the hit's {HIT_WINDOW:.0f} s, triangles: its yaw rate "
                 f"(ESC on: {_contacts_text(results['on'])}; off: "
                 f"{_contacts_text(results['off'])})", fontsize=10)
    return save_figure(fig, out, f"fig{number}_{severity}_responses")


def _mark_hit_and_peak(ax, result: Result, color: str):
    """On the yaw-rate panel: the hit's yaw rate (its extreme within HIT_WINDOW after the
    first contact, shaded) and, when it comes later, the peak |yaw rate|, which is then not
    the hit's but what the driver, the ESC or the tires made of it."""
    m = result.metrics
    t_c = m.first_contact_time_s
    ax.axvspan(t_c, t_c + HIT_WINDOW, color="0.85", alpha=0.25, lw=0)
    in_hit = (result.time >= t_c) & (result.time <= t_c + HIT_WINDOW)
    k = np.flatnonzero(in_hit)[np.argmax(np.abs(result.target.yaw_rate[in_hit]))]
    ax.plot(result.time[k], math.degrees(m.hit_yaw_rate_rad_s), "v", color=color, mec="k")
    ax.annotate(f"hit: {math.degrees(m.hit_yaw_rate_rad_s):.0f}", (result.time[k],
                math.degrees(m.hit_yaw_rate_rad_s)), xytext=(4, -12),
                textcoords="offset points", fontsize=8, color=color)
    if m.peak_yaw_rate_time_s > t_c + HIT_WINDOW:
        j = int(np.argmax(np.abs(result.target.yaw_rate)))
        value = math.degrees(result.target.yaw_rate[j])
        ax.plot(result.time[j], value, "o", color=color, mec="k")
        late = result.time[j] > 0.6 * result.time[-1] + 0.4 * (t_c - 1.0)  # right of the axis
        ax.annotate(f"peak {value:.0f} at {result.time[j]:.2f} s: after the hit",
                    (result.time[j], value), xytext=(-4 if late else 4, 4),
                    textcoords="offset points", ha="right" if late else "left", fontsize=8,
                    color=color)


def _global_point(track, i, x, y):
    """A body-frame point of a car at sample i in the global frame [m]."""
    c, s = np.cos(track.heading[i]), np.sin(track.heading[i])
    return track.X[i] + c * x - s * y, track.Y[i] + s * x + c * y


def _contacts_text(result: Result) -> str:
    times = ", ".join(f"{c.time:.2f}" for c in result.contacts)
    return f"{len(result.contacts)} contacts at {times} s"


def esc_study(out: str | Path, animate: bool = False, pursuer: str = PURSUER_DEFAULT,
              table_format: str = "csv", progress: bool = False) -> dict:
    """Run the four cases with the pursuer doing ``pursuer`` after the hit; write Figs.
    10-13 (PNG, SVG), esc_summary.json and esc.csv (or .parquet: a row a case) into ``out``,
    and with ``animate`` a GIF of each case (mild_esc_on.gif, ...; ``progress``: a bar in
    frames for each). The returned "warnings" are late re-contacts, "table" the case table."""
    out = Path(out)
    prepare_folder(out)
    results = {(sev, esc): simulate(esc_scenario(sev, esc, pursuer))
               for sev in ("mild", "severe") for esc in ("on", "off")}
    summary = {f"{sev}_esc_{esc}": case_summary(r) for (sev, esc), r in results.items()}
    warnings = [w for (sev, esc), r in results.items()
                if (w := late_recontact_warning(r.contacts, f"{sev} PIT, ESC {esc}"))]
    figures = []
    for sev, (traj, resp) in (("mild", (10, 11)), ("severe", (12, 13))):
        pair = {esc: results[(sev, esc)] for esc in ("on", "off")}
        figures += _trajectories(pair, sev, traj, out)
        figures += _responses(pair, sev, resp, out)
    write_json(out / "esc_summary.json", summary)
    table = write_table(cases_dataset({"cases": summary}), out / "esc", table_format)
    if animate:
        from pitsim.animate import animate_run

        for (sev, esc), result in results.items():
            outcome = "spins out" if result.metrics.spin_out else "recovers"
            figures.append(animate_run(result, out / f"{sev}_esc_{esc}.gif", speed=1.0,
                                       label=f"{sev} PIT, ESC {esc}: {outcome}",
                                       progress=progress))
    return {"summary": summary, "results": results, "figures": figures, "warnings": warnings,
            "table": table}


# --- FMVSS 126 sine with dwell ------------------------------------------------------------

SWD_FREQUENCY = 0.7  # [Hz]
SWD_DWELL = 0.5  # [s]
SWD_START = 1.0  # [s] of straight driving before the steering begins
SWD_SPEED = 80 / 3.6  # [m/s], 80 km/h


def sine_with_dwell(amplitude: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Steering-wheel angle table of the FMVSS 126 sine-with-dwell input [s], [rad] and the
    time of completion of steer [s] (49 CFR 571.126, S7.9: a 0.7 Hz sine, with a 500 ms dwell
    at its second peak; the first peak to the left)."""
    f = SWD_FREQUENCY
    rise = np.linspace(0.0, 0.75 / f, 200)
    back = np.linspace(0.0, 0.25 / f, 60)
    t = np.concatenate([[0.0], SWD_START + rise, SWD_START + 0.75 / f + SWD_DWELL + back,
                        [SWD_START + 60.0]])
    angle = np.concatenate([[0.0], amplitude * np.sin(2 * np.pi * f * rise),
                            -amplitude * np.cos(2 * np.pi * f * back), [0.0]])
    completion = SWD_START + 0.75 / f + SWD_DWELL + 0.25 / f
    return t, angle, completion


def sine_with_dwell_test(amplitude: float, esc: str, vehicle: str = "big_sedan",
                         road_friction: float = 1.0) -> dict:
    """Run the sine-with-dwell manoeuvre and apply the FMVSS 126 lateral-stability criteria:
    the yaw rate 1.0 s after completion of steer below 35 % of its first peak, 1.75 s after
    below 20 %."""
    from pitsim.config import load_esc, load_vehicle
    from pitsim.core.run import run_open_loop
    from pitsim.core.types import NO_ESC, ModelOptions, VehicleState

    params = load_vehicle(vehicle).params()
    controller = load_esc().params() if esc == "on" else NO_ESC
    t_table, angle, completion = sine_with_dwell(amplitude)
    run = run_open_loop(VehicleState(0.0, 0.0, 0.0, SWD_SPEED, 0.0, 0.0, 0.0, 0.0), t_table,
                        angle, completion + 3.0, 1e-3, params,
                        ModelOptions(road_friction, 0, 0, 0), controller,
                        Scenario.model_fields["control_period"].default)
    r = run.state[:, 5]
    first_peak = float(np.max(np.abs(r[run.time < SWD_START + 0.75 / SWD_FREQUENCY])))
    scale = first_peak if first_peak > 0 else 1.0  # no steering: ratios are zero
    at_1 = abs(float(np.interp(completion + 1.0, run.time, r))) / scale
    at_175 = abs(float(np.interp(completion + 1.75, run.time, r))) / scale
    return {"first_peak_yaw_rate_rad_s": first_peak, "ratio_1_0_s": at_1,
            "ratio_1_75_s": at_175, "passes": at_1 < 0.35 and at_175 < 0.20,
            "heading_change_rad": float(run.state[-1, 2]), "run": run}
