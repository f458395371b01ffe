"""The ESC-plus-driver study (Figs. 10-13 of the paper): a mild and a severe PIT at 50 mph on
a target with and without ESC, its skilled driver counter-steering after the hit.

Mild and severe differ only in how the pursuer hits (docs/esc.md): the severe PIT is the
paper's nominal one (lateral clearance 0.8 m, 260 deg/s); the mild one starts closer and
steers gently (0.3 m, 120 deg/s), so the pursuer meets the target with less yaw rate and the
target leaves the first collision with about half the yaw rate. The pursuer releases its
steering after the contact. Contact at about 14 s, after straight driving, as in the paper.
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
from pitsim.core.contact import outline_corners  # noqa: E402
from pitsim.plots import save_figure  # noqa: E402
from pitsim.simulate import Result, simulate  # noqa: E402
from pitsim.studies import json_text, prepare_folder, validity_columns  # noqa: E402

MPH = 0.44704
COMMON = {
    "speed": 50 * MPH,
    "steer_start": 13.45,
    "duration_after_contact": 6.0,
    "target_driver": "skilled",
    "pursuer_steering_after_contact": "release",
}
SEVERITY = {
    "mild": {"lateral_clearance": 0.3, "steering_rate": "120 deg/s"},
    "severe": {"lateral_clearance": 0.8, "steering_rate": "260 deg/s"},
}
WHEELS = ("FL", "FR", "RL", "RR")
COLORS = {"on": "#2a9d8f", "off": "#e76f51"}


def esc_scenario(severity: str, esc: str, **overrides) -> Scenario:
    """The scenario of one of the four cases (``overrides`` for studies around them)."""
    keys = {**COMMON, **SEVERITY[severity], "target_esc": esc, **overrides}
    return Scenario(**keys)


def sideslip(result: Result) -> np.ndarray:
    """The target's sideslip angle beta = atan2(vy, vx) [rad]."""
    return np.arctan2(result.target.vy, result.target.vx)


def case_summary(result: Result) -> dict:
    m = result.metrics
    s = result.scenario
    return {
        "spin_out": m.spin_out,
        "heading_change_end_deg": math.degrees(m.heading_change_rad),
        "max_heading_change_deg": math.degrees(m.max_heading_change_rad),
        "peak_yaw_rate_deg_s": math.degrees(m.peak_yaw_rate_rad_s),
        "peak_sideslip_deg": math.degrees(float(np.max(np.abs(sideslip(result))))),
        "yaw_rate_index_deg_s": math.degrees(m.yaw_rate_index_rad_s),
        "first_contact_time_s": m.first_contact_time_s,
        "peak_brake_pressure_bar": float(result.brake_pressure.max() / 1e5),
        **validity_columns(m),
        "impact": {
            "speed_m_s": s.speed,
            "lateral_clearance_m": s.lateral_clearance,
            "steering_rate_deg_s": math.degrees(s.steering_rate),
            "restitution": s.restitution,
            "tangential_ratio": s.tangential_ratio,
            "road_friction": s.road_friction,
            "target_impact_offset_m": s.target_impact_offset,
            "pursuer_impact_offset_m": s.pursuer_impact_offset,
            "pursuer_steering_after_contact": s.pursuer_steering_after_contact,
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
                corners = outline_corners(track.X[i], track.Y[i], track.heading[i],
                                          vehicle.a + vehicle.front_overhang,
                                          vehicle.b + vehicle.rear_overhang, vehicle.half_width)
                ax.add_patch(Polygon(corners, closed=True, fill=False, ec=color, lw=1.1))
                ax.plot(corners[[3, 0], 0], corners[[3, 0], 1], color=color, lw=3,
                        label=f"{label} (heavy edge: front)" if n == 0 else None)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_ylabel("Y [m]")
        ax.set_xlabel("X along the road [m]")
        verdict = "spins out" if r.metrics.spin_out else "recovers"
        ax.set_title(f"ESC {esc}: target {verdict} (heading change at the end "
                     f"{math.degrees(r.metrics.heading_change_rad):.0f} deg)", fontsize=10)
        ax.legend(fontsize=8, loc="upper left")
        ax.autoscale_view()
    fig.suptitle(f"Fig. {number}: vehicle trajectories in a {severity} PIT at 50 mph "
                 "(outlines every 0.5 s from 1 s before contact)", fontsize=11)
    return save_figure(fig, out, f"fig{number}_{severity}_trajectories")


def _responses(results: dict[str, Result], severity: str, number: int, out: Path):
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), layout="constrained", sharex=True)
    for esc in ("on", "off"):
        r = results[esc]
        color = COLORS[esc]
        label = f"ESC {esc}"
        axes[0, 0].plot(r.time, np.degrees(r.target.yaw_rate), color=color, label=label)
        axes[1, 0].plot(r.time, np.degrees(sideslip(r)), color=color, label=label)
        axes[1, 1].plot(r.time, np.degrees(r.target.steer) * r.target_vehicle.steering_ratio,
                        color=color, label=label)
        if esc == "on":
            for w, ls in zip(range(4), ("-", "--", "-.", ":"), strict=True):
                axes[0, 1].plot(r.time, r.brake_pressure[:, w] / 1e5, ls, color=color,
                                label=f"{WHEELS[w]}")
    t_c = results["on"].metrics.first_contact_time_s
    for ax, label in zip(axes.flat, ("target yaw rate [deg/s]", "brake pressure, ESC on [bar]",
                                     "target sideslip angle [deg]",
                                     "driver steering-wheel angle [deg]"), strict=True):
        ax.axvline(t_c, color="k", lw=0.8, ls=":")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_xlim(t_c - 1.0, results["on"].time[-1])
    for ax in axes[-1]:
        ax.set_xlabel("time [s] (dotted: first contact)")
    fig.suptitle(f"Fig. {number}: responses of the target in a {severity} PIT at 50 mph, "
                 "skilled driver, ESC on vs off", fontsize=11)
    return save_figure(fig, out, f"fig{number}_{severity}_responses")


def esc_study(out: str | Path, animate: bool = False) -> dict:
    """Run the four cases; write Figs. 10-13 (PNG, SVG) and esc_summary.json into ``out``,
    and with ``animate`` a GIF of each case (mild_esc_on.gif, ...)."""
    out = Path(out)
    prepare_folder(out)
    results = {(sev, esc): simulate(esc_scenario(sev, esc))
               for sev in ("mild", "severe") for esc in ("on", "off")}
    summary = {f"{sev}_esc_{esc}": case_summary(r) for (sev, esc), r in results.items()}
    figures = []
    for sev, (traj, resp) in (("mild", (10, 11)), ("severe", (12, 13))):
        pair = {esc: results[(sev, esc)] for esc in ("on", "off")}
        figures += _trajectories(pair, sev, traj, out)
        figures += _responses(pair, sev, resp, out)
    tmp = out / ".esc_summary.json.tmp"
    tmp.write_text(json_text(summary))
    tmp.replace(out / "esc_summary.json")
    if animate:
        from pitsim.animate import animate_run

        for (sev, esc), result in results.items():
            outcome = "spins out" if result.metrics.spin_out else "recovers"
            figures.append(animate_run(result, out / f"{sev}_esc_{esc}.gif", speed=1.0,
                                       label=f"{sev} PIT, ESC {esc}: {outcome}"))
    return {"summary": summary, "results": results, "figures": figures}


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
    from pitsim.core.engine import run_open_loop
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
