"""pitsim app without a browser: the controls are the CLI's keys, the page runs what
``pitsim run`` runs, saved files reproduce the run, the views keep the physics, studies
load their cases exactly. (The browser tests are in test_app_browser.py.)"""

import dataclasses
import html
import json
import math
import re
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
from pydantic import Field

pytest.importorskip("panel", reason="the app extra is not installed: pip install -e '.[app]'")

from pitsim import Scenario, load_scenario, simulate  # noqa: E402
from pitsim.app.controls import (  # noqa: E402
    DEFAULT_GROUP,
    Control,
    build_controls,
    check_files,
    folder_files,
    group_of,
)
from pitsim.app.page import Explorer  # noqa: E402
from pitsim.config import ConfigError, bounds_text, quantity, scenario_help  # noqa: E402


def shown_error(page) -> str:
    """The page's error line as a person reads it."""
    return html.unescape(re.sub(r"<[^>]+>", "", page.live.error.object))


def pitsim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pitsim", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def cli_help_keys():
    proc = pitsim("run", "--help")
    assert proc.returncode == 0, proc.stderr
    return set(re.findall(r"^\s{2}(\w+)(?: \[[^\]]*\])? = ", proc.stdout, flags=re.M))


def test_the_page_has_a_control_for_every_cli_key_and_no_other(cli_help_keys):
    page = Explorer()
    assert cli_help_keys == set(Scenario.model_fields)  # the parse of --help is complete
    assert set(page.sidebar.widgets) == cli_help_keys
    def walk(layout):
        yield layout
        for child in getattr(layout, "objects", []):
            yield from walk(child)

    shown = {id(w) for w in walk(page.sidebar.accordion)}
    assert all(id(w) in shown for w in page.sidebar.widgets.values())  # every control is shown


def test_controls_carry_the_models_unit_range_and_default():
    help_rows = {row[0]: row for row in scenario_help()}
    for key, c in build_controls().items():
        field = Scenario.model_fields[key]
        assert group_of(key) != DEFAULT_GROUP, f"{key}: add it to a group (GROUP_RULES)"
        if c.kind == "number":
            assert c.unit == help_rows[key][1]
            assert c.default == pytest.approx(float(help_rows[key][2]), rel=1e-12)
            assert c.bounds == bounds_text(field)
            assert c.lower < c.default <= c.upper or c.lower <= c.default <= c.upper
        elif c.kind == "choice":
            assert c.default == field.default and c.default in c.choices
    steering = build_controls()["steering_rate"]
    assert (steering.unit, steering.default, steering.upper) == ("deg/s", 260.0, 2000.0)


def test_a_new_key_gets_a_control_without_a_second_list():
    class Extended(Scenario):
        pursuer_speed: quantity("m/s") = Field(17.88, gt=0, le=70, description="pursuer")
        input_table: list[list[float]] = Field([[0.0, 0.0]], description="a table")
        brand_new: quantity("m") = Field(1.0, ge=0, le=3, description="unknown to groups")

    controls = build_controls(Extended)
    assert set(controls) == set(Extended.model_fields)
    assert controls["pursuer_speed"].group == "maneuver"
    assert controls["pursuer_speed"].unit == "m/s"
    assert controls["input_table"].kind == "toml"
    assert controls["input_table"].default == "[[0.0, 0.0]]"
    assert controls["brand_new"].group == DEFAULT_GROUP
    assert controls["brand_new"].bounds == "between 0 m and 3 m"


@pytest.fixture(scope="module")
def page():
    return Explorer()


def set_control(page, key, value):
    page.sidebar.widgets[key].value = value


def test_a_changed_control_shows_the_index_of_pitsim_run(page, tmp_path):
    set_control(page, "lateral_clearance", 0.6)
    proc = pitsim("run", "--set", "lateral_clearance=0.6", "--out", tmp_path, "--quiet")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    shown = page.live.view.result.metrics.as_dict()
    assert shown == summary["metrics"]  # identical numbers, not close ones
    # a closer start hits sooner and softer: the paper's trend of Fig. 6
    nominal = simulate().metrics
    assert shown["first_contact_time_s"] < nominal.first_contact_time_s
    assert abs(shown["yaw_rate_index_rad_s"]) < abs(nominal.yaw_rate_index_rad_s)
    set_control(page, "lateral_clearance", 0.8)
    assert page.overrides == {}  # back at the default: nothing set


def test_a_bad_value_shows_the_cli_error_line(page):
    before = page.live.view
    set_control(page, "restitution", 1.5)
    proc = pitsim("run", "--set", "restitution=1.5", "--quiet")
    assert proc.returncode == 2
    assert shown_error(page) == proc.stderr.strip()
    assert page.live.view is before  # the last valid run stays on the page
    set_control(page, "restitution", 0.45)
    assert page.live.error.object == ""


def test_an_impossible_combination_shows_the_cli_error_line(page):
    set_control(page, "target_impact_offset", 2.0)  # behind the target's rear bumper
    proc = pitsim("run", "--set", "target_impact_offset=2.0", "--quiet")
    assert proc.returncode == 2
    assert shown_error(page) == proc.stderr.strip()
    set_control(page, "target_impact_offset", 0.9)


def test_the_saved_toml_reproduces_the_run_through_pitsim_run(tmp_path):
    page = Explorer()
    page.load_toml(b'speed = "50 mph"\nsteering_rate = 300\n', "mine.toml")
    set_control(page, "lateral_clearance", 1.1)
    set_control(page, "pursuer_after_contact", "hold")
    set_control(page, "road_friction", 0.7)
    path = tmp_path / "saved.toml"
    path.write_text(page.scenario_text())
    assert load_scenario(path) == page.live.view.result.scenario  # every SI value bit-identical
    out = tmp_path / "out"
    proc = pitsim("run", path, "--out", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    # the downloads are pitsim run's files, byte for byte
    assert page._written("summary.json") == (out / "summary.json").read_bytes()
    assert page._written("timeseries.csv") == (out / "timeseries.csv").read_bytes()


def test_a_loaded_file_with_a_typo_names_the_file_and_the_key():
    page = Explorer()
    page.load_toml(b"speeed = 20\n", "typo.toml")
    assert shown_error(page) == \
        "error: scenario typo.toml: unknown key 'speeed': did you mean 'speed'?"
    page.load_toml(b"speed = [", "broken.toml")
    assert shown_error(page).startswith("error: broken.toml: not a valid TOML file")


def test_files_outside_the_folder_are_refused(tmp_path):
    controls = build_controls()
    with pytest.raises(ConfigError, match="target_vehicle = '/etc/passwd': must be one of"):
        check_files({"target_vehicle": "/etc/passwd"}, controls, tmp_path)
    (tmp_path / "heavy.toml").write_text("")
    resolved = check_files({"target_vehicle": "heavy.toml", "pursuer_vehicle": "suv"},
                           controls, tmp_path)
    assert resolved == {"target_vehicle": str(tmp_path / "heavy.toml"),
                        "pursuer_vehicle": "suv"}
    # a key that takes a TOML value (a table over time) may name a file: the folder's only
    table = Control("input_table", "other", "toml", "", "", "a table or a file")
    with pytest.raises(ConfigError, match="input_table = '/etc/hostname': files are read"):
        check_files({"input_table": "/etc/hostname"}, {"input_table": table}, tmp_path)
    assert check_files({"input_table": "heavy.toml"}, {"input_table": table}, tmp_path) == \
        {"input_table": str(tmp_path / "heavy.toml")}
    page = Explorer(tmp_path)
    with pytest.raises(ConfigError, match="only inside --folder"):
        page.studies.open_study(tmp_path.parent)


def test_an_uploaded_scenario_reads_no_file_outside_the_folder(tmp_path):
    """A scenario TOML uploaded to the page may name input tables only inside --folder:
    "../../etc/passwd" (relative to the upload's temporary folder), "~/x.csv" and a symlink
    inside the folder pointing out of it are refused with a line naming the key, and no
    message shows a line of the file."""
    folder = tmp_path / "work"
    folder.mkdir()
    secret = tmp_path / "secret.csv"
    secret.write_text("root:x:0:0:root:/root:/bin/bash\n")
    (folder / "escape.csv").symlink_to(secret)
    (folder / "escape.toml").symlink_to(tmp_path / "elsewhere.toml")
    (tmp_path / "elsewhere.toml").write_text("a = 1\n")
    page = Explorer(folder)
    for name in ("../../etc/passwd", "~/x.csv", "escape.csv", str(secret)):
        page.load_toml(f'target_inputs = "{name}"\n'.encode(), "upload.toml")
        shown = shown_error(page)
        assert shown == (f"error: target_inputs = {name!r}: files are read only inside the "
                         "folder given to pitsim app --folder"), shown
        assert "root:x" not in shown
    assert "escape.csv" not in folder_files(folder, ("*.toml", "*.csv"))
    assert "escape.toml" not in folder_files(folder)  # not offered as a vehicle file either
    (folder / "steer.csv").write_text("time_s,brake_m_s2\n0,0\n1,0\n")  # inside: read
    page.load_toml(b'target_inputs = "steer.csv"\n', "upload.toml")
    assert shown_error(page) == ""
    assert page.overrides["target_inputs"] == str(folder / "steer.csv")


def test_a_table_file_that_is_not_a_table_is_not_echoed(tmp_path):
    """The error of an input table whose first line is not a header of columns does not
    show that line; a misspelt column name is still named."""
    passwd = tmp_path / "passwd.csv"
    passwd.write_text("root:x:0:0:root:/root:/bin/bash\n1\n")
    with pytest.raises(ConfigError) as caught:
        load_scenario(None, {"target_inputs": str(passwd)})
    assert "root" not in str(caught.value).replace(str(passwd), "")
    assert "1 unknown column(s): not a table of inputs" in str(caught.value)
    typo = tmp_path / "typo.csv"
    typo.write_text("time_s,steering_deg\n0,0\n")
    with pytest.raises(ConfigError, match=r"\(unknown: steering_deg\)"):
        load_scenario(None, {"target_inputs": str(typo)})


def test_studies_are_offered_only_inside_the_folder(tmp_path):
    """A symlink inside --folder to a study outside it is neither offered nor opened."""
    from pitsim.app.studies import study_folders

    folder, outside = tmp_path / "work", tmp_path / "outside"
    (outside / "results.zarr").mkdir(parents=True)
    folder.mkdir()
    (folder / "linked").symlink_to(outside)
    assert study_folders(folder) == []
    page = Explorer(folder)
    with pytest.raises(ConfigError, match="only inside --folder"):
        page.studies.open_study(folder / "linked")


def test_the_top_view_keeps_the_cars_rigid_and_the_contacts_on_the_target(page):
    view = page.live.view
    r = view.result
    for frame in (0, len(view.index) // 2, len(view.index) - 1):
        data = view.outlines(frame)
        for xs, ys, vehicle in zip(data["xs"], data["ys"],
                                   (r.target_vehicle, r.pursuer_vehicle), strict=True):
            area = 0.5 * abs(np.dot(xs, np.roll(ys, 1)) - np.dot(ys, np.roll(xs, 1)))
            length = vehicle.a + vehicle.b + vehicle.front_overhang + vehicle.rear_overhang
            assert area == pytest.approx(length * 2 * vehicle.half_width, abs=1e-9)  # [m^2]
    first = view.contacts()
    c = r.contacts[0]
    i = int(np.searchsorted(r.time, c.time))
    # the first contact is on the target's right side, target_impact_offset behind its axle
    heading = r.target.heading[i]
    dx, dy = first["x"][0] - r.target.X[i], first["y"][0] - r.target.Y[i]
    along = dx * math.cos(heading) + dy * math.sin(heading)
    across = -dx * math.sin(heading) + dy * math.cos(heading)
    assert along == pytest.approx(-(r.target_vehicle.b + r.scenario.target_impact_offset),
                                  abs=0.01)  # [m]
    assert across == pytest.approx(-r.target_vehicle.half_width, abs=0.01)  # [m]


def test_the_time_series_are_the_runs_in_display_units(page):
    view = page.live.view
    series = view.series()
    r = view.result
    before = series["t"] < r.metrics.first_contact_time_s
    # before the contact the target drives straight: no yaw, no sideslip, no load transfer
    for name in ("yaw_rate", "lateral_velocity", "sideslip", "load_transfer", "contact_force"):
        assert np.abs(series[name][before]).max() < 1e-9
    after = ~before
    vx, vy = r.target.vx[view.index][after], r.target.vy[view.index][after]
    wrapped = (series["sideslip"][after] - np.degrees(np.arctan2(vy, vx)) + 180) % 360 - 180
    assert np.abs(wrapped).max() < 1e-9  # the same angle, unwrapped through the spin
    assert series["j"].max() == pytest.approx(r.metrics.peak_j_m_s, rel=0.02)  # sampled


def test_pinning_a_and_changing_b_shows_both():
    page = Explorer()
    page.live.pin()
    set_control(page, "lateral_clearance", 1.2)
    a, b = page.live.pinned.result.metrics, page.live.view.result.metrics
    assert a == simulate().metrics
    assert b == simulate(Scenario(lateral_clearance=1.2)).metrics
    assert len(page.live.src["A"]["track"].data["tx"]) > 100
    assert len(page.live.src["A"]["now"].data["xs"]) == 2
    # a later start from further out: the pursuer reaches the target later (Eq. 2)
    assert b.first_contact_time_s > a.first_contact_time_s
    table = page.live.metrics.object
    assert "A (pinned)" in table and "B - A" in table
    assert f"{math.degrees(b.yaw_rate_index_rad_s) - math.degrees(a.yaw_rate_index_rad_s):.2f}" \
        in table
    assert "lateral_clearance: A default &rarr; B 1.2" in page.live.compare_text.object


def test_the_plots_carry_few_renderers_and_the_outlines_go_exactly_as_json(page):
    """Each renderer costs a style recalculation and its CSS reads at every repaint (Bokeh
    3.9, docs/performance.md): no Bokeh title or legend, one time axis per column of the
    series, frames of one height. The outlines travel as lists, the same floats."""
    from bokeh.models import Legend

    from pitsim.app.live import TS_COLUMNS

    series = page.live.series_plots
    assert len(series) == 6
    for fig in (page.live.top, *series):
        assert fig.title is None
        assert not [r for r in fig.center if isinstance(r, Legend)]
        assert all(axis.minor_tick_line_color is None for axis in (*fig.xaxis, *fig.yaxis))
    assert sum(len(f.xaxis) for f in series) == TS_COLUMNS
    assert len({f.frame_height for f in series}) == 1
    now = page.live.src["B"]["now"].data
    frame = page.live.view.frame_at(page.live._shown_time)
    expected = page.live.view.outlines(frame)
    for key in ("xs", "ys", "fx", "fy"):
        assert all(isinstance(v, list) for v in now[key])
        assert now[key] == [a.tolist() for a in expected[key]]  # bit for bit [m]


def test_the_controls_skip_panels_wait_for_more_events():
    """Panel processes a browser event after a 50 ms wait (Syncable._debounce, private):
    the controls turn it off. Fails if a Panel release renames or drops the mechanism."""
    from panel.reactive import Syncable

    assert Syncable._debounce == 50  # [ms] Panel 1.9's wait
    page = Explorer()
    number = page.sidebar.widgets["lateral_clearance"]
    assert number._debounce == number._slider._debounce == number._value_edit._debounce == 0
    assert page.sidebar.widgets["side"]._debounce == 0


def test_the_views_ranges_hold_both_runs_at_equal_scales_in_the_top_view():
    """The ranges are set by the server (no range recomputed in the browser): every point
    of A and B is inside them, and a metre is as long in X as in Y on the screen."""
    page = Explorer()
    page.live.pin()
    set_control(page, "lateral_clearance", 0.4)
    runs = (page.live.view, page.live.pinned)
    x, y = page.live.top.x_range, page.live.top.y_range
    for frame_px in ((1165, 330), (700, 400)):  # the browser reports the frame's size
        for name, px in zip(("inner_width", "inner_height"), frame_px, strict=True):
            page.live.top.set_from_json(name, px)  # as the browser's message sets it
        assert (x.end - x.start) / frame_px[0] == pytest.approx(
            (y.end - y.start) / frame_px[1], rel=1e-12)  # [m/px]
        for run in runs:
            ghosts = run.ghosts()
            for xs, ys in zip(ghosts["xs"], ghosts["ys"], strict=True):
                assert x.start < xs.min() and xs.max() < x.end  # [m]
                assert y.start < ys.min() and ys.max() < y.end
            assert (x.reset_start, x.reset_end) == (x.start, x.end)  # what reset returns to
    for name, rng in page.live.y_ranges.items():
        for run in runs:
            values = run.series()[name]
            assert rng.start < values.min() <= values.max() < rng.end, name
    assert page.live.t_range.start == page.live.pinned.time[0] == page.live.view.time[0]
    assert page.live.t_range.end == max(page.live.view.time[-1], page.live.pinned.time[-1])  # [s]


@pytest.fixture(scope="module")
def study_folder(tmp_path_factory):
    from pitsim.studies.grid import Axis, run_grid
    from pitsim.studies.montecarlo import Sample, _spec, draw_samples
    from pitsim.studies.store import open_store, run_chunk

    folder = tmp_path_factory.mktemp("studies")
    run_grid([Axis.parse("lateral_clearance=0.4,0.8,1.2"),
              Axis.parse("steering_rate=180,260deg/s")], {"speed": "45 mph"},
             folder / "grid", progress=False)
    samples = [Sample.parse("restitution=uniform(0.2,0.6)"),
               Sample.parse("road_friction=uniform(0.6,1.0)")]
    base = {"duration_after_contact": 2.5}
    store = folder / "mc" / "results.zarr"
    open_store(store, _spec(samples, base, 8, 3, 8),
               lambda: (draw_samples(samples, 8, 3), {}), 8, resume=False)
    run_chunk(str(store), 0, 8, base)  # the dask task's work, in this process
    return folder


def test_studies_are_found_and_their_cases_load_exactly(study_folder):
    from pitsim.app.studies import open_study, study_folders

    assert study_folders(study_folder) == [study_folder / "grid", study_folder / "mc"]
    page = Explorer(study_folder)
    for name, n in (("grid", 6), ("mc", 8)):
        page.studies.open_study(study_folder / name)
        assert len(page.studies.case_table.value) == n
        study = open_study(study_folder / name)
        for case in (0, n - 1):
            page.load_case(case)
            assert page.live.error.object == ""
            shown = dataclasses.asdict(page.live.view.result.metrics)  # the declared fields
            stored = {k: study.metrics[k][case] for k in shown}
            assert shown == pytest.approx(stored, rel=0, abs=0)  # the study's own numbers
    grid = open_study(study_folder / "grid")
    assert grid.base == {"speed": "45 mph"}
    assert sorted(set(grid.inputs["steering_rate"])) == pytest.approx([180, 260])


def test_the_risk_map_is_the_share_of_spin_outs(study_folder):
    from pitsim.app.studies import open_study

    grid = open_study(study_folder / "grid")
    xv, yv, p = grid.spin_out_probability("lateral_clearance", "steering_rate")
    assert xv == pytest.approx([0.4, 0.8, 1.2]) and yv == pytest.approx([180, 260])
    cases = grid.metrics["spin_out"].reshape(3, 2)  # one case per cell: 0 or 1
    assert np.array_equal(p, cases)
    mc = open_study(study_folder / "mc")
    _, _, p = mc.spin_out_probability("restitution", "road_friction", bins=2)
    ok = ~np.isnan(p)
    assert ((p[ok] >= 0) & (p[ok] <= 1)).all()
    assert mc.statistics is None  # no statistics.json written for this store


def test_a_study_over_a_choice_shows_a_risk_bar_per_name_and_mirrored_sides_agree(tmp_path):
    """A grid over a choice key (side) has a risk map with a bar per name at 0, 1, ... (its
    values cannot be subtracted: the map failed and stayed empty, its error on the other
    tab); the mirrored maneuver spins out exactly as the original (docs/conventions.md)."""
    from pitsim.studies.grid import Axis, run_grid

    run_grid([Axis.parse("side=left,right")], {}, tmp_path / "side", progress=False)
    page = Explorer(tmp_path)
    page.studies.open_study(tmp_path / "side")
    assert page.studies.error.object == "" and page.live.error.object == ""
    fig = page.studies.risk_pane.object
    assert fig.xaxis[0].major_label_overrides == {0: "left", 1: "right"}
    bars = fig.renderers[0].data_source.data
    spin = page.studies.study.metrics["spin_out"]
    assert list(bars["x"]) == [0.0, 1.0] and list(bars["top"]) == list(spin) == [1.0, 1.0]


def test_a_study_that_fails_to_open_says_so_in_the_studies_panel(tmp_path):
    """Open on a folder whose study is gone shows one error line in the studies panel, where
    the person looks, and leaves the live run's error line alone."""
    import shutil

    from pitsim.studies.grid import Axis, run_grid

    run_grid([Axis.parse("lateral_clearance=0.7")], {}, tmp_path / "gone", progress=False)
    page = Explorer(tmp_path)
    shutil.rmtree(tmp_path / "gone" / "results.zarr")
    page.studies.study_open.clicks += 1
    assert "no results.zarr (not a finished pitsim study folder)" in page.studies.error.object
    assert page.live.error.object == ""


def test_an_emptied_number_box_shows_the_default_and_runs_it():
    """An emptied number box means the key's default, as an emptied TOML box does: the box
    shows it (not NaN) and the run is the default's."""
    page = Explorer()
    set_control(page, "lateral_clearance", 0.6)
    assert page.overrides == {"lateral_clearance": 0.6}
    box = page.sidebar.widgets["lateral_clearance"]._value_edit  # the slider's number box
    box.value = None  # what the browser sends for an emptied box
    assert (box.value, page.sidebar.widgets["lateral_clearance"].value) == (0.8, 0.8)
    assert page.overrides == {} and page.live.error.object == ""
    assert page.live.view.result.metrics == Explorer().live.view.result.metrics
    set_control(page, "lateral_clearance", 0.6)
    set_control(page, "lateral_clearance", float("nan"))
    assert page.sidebar.widgets["lateral_clearance"].value == 0.8 and page.overrides == {}


def test_pitsim_app_serves_locally_warns_for_other_hosts_and_stops_on_ctrl_c(tmp_path):
    from pitsim.app.browser import free_port

    proc = pitsim("app", "--folder", tmp_path / "missing")
    assert proc.returncode == 2 and "--folder" in proc.stderr and "Traceback" not in proc.stderr
    port = free_port()
    # 127.0.0.2 is loopback, but not the default: the warning shows, nothing is exposed
    server = subprocess.Popen([sys.executable, "-m", "pitsim", "app", "--no-browser",
                               "--host", "127.0.0.2", "--port", str(port)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              stdin=subprocess.DEVNULL,
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 180
        while True:
            try:  # the first page is built while it is asked for: seconds on a loaded machine
                with urllib.request.urlopen(f"http://127.0.0.2:{port}/", timeout=60) as page:
                    assert page.status == 200
                    assert b"pitsim" in page.read()
                    break
            except OSError:
                assert server.poll() is None, server.stderr.read()
                assert time.monotonic() < deadline
                time.sleep(0.5)
        server.send_signal(signal.SIGINT)
        out, err = server.communicate(timeout=30)
    finally:
        if server.poll() is None:
            server.kill()
            server.communicate()  # reaped, its pipes closed: no warning in the next test
    assert server.returncode == 0, err
    assert "warning: --host 127.0.0.2: the app has no login" in err
    assert "Traceback" not in out + err
    assert "pitsim app stopped" in out


def test_reset_returns_every_control_to_the_papers_nominal_case():
    page = Explorer()
    page.load_toml(b'speed = "50 mph"\nside = "left"\n', "mine.toml")
    assert page.sidebar.widgets["speed"].value == pytest.approx(22.352)
    # the mirror image: the same yaw-rate index with the opposite sign
    assert page.live.view.result.metrics.yaw_rate_index_rad_s > 0
    page._reset()
    assert page.overrides == {}
    assert page.sidebar.widgets["speed"].value == build_controls()["speed"].default
    assert page.sidebar.widgets["side"].value == "right"
    assert page.live.view.result.metrics == simulate().metrics


def test_the_browser_tests_find_chromium_where_distributions_put_it(tmp_path, monkeypatch):
    """chromium and chromedriver are looked up on PATH under their distributions' names
    (Ubuntu's snap: chromium-browser, chromium.chromedriver), then in the known folders; a
    path given in PITSIM_CHROMIUM wins (and a wrong one is reported as missing)."""
    from pitsim.app import browser

    for name in ("chromium-browser", "chromium.chromedriver"):
        (tmp_path / name).write_text("#!/bin/sh\n")
        (tmp_path / name).chmod(0o755)
    monkeypatch.setattr(browser, "KNOWN_FOLDERS", ())
    monkeypatch.delenv("PITSIM_CHROMIUM", raising=False)
    monkeypatch.delenv("PITSIM_CHROMEDRIVER", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert browser.chromium_paths() == (str(tmp_path / "chromium-browser"),
                                        str(tmp_path / "chromium.chromedriver"))
    monkeypatch.setenv("PITSIM_CHROMIUM", str(tmp_path / "missing"))
    assert browser.chromium_paths()[0] is None and not browser.chromium_available()
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.delenv("PITSIM_CHROMIUM")
    assert browser.chromium_paths() == (None, None)
