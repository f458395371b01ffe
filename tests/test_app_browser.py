"""pitsim app in a real headless Chromium (Debian's chromium + chromedriver, via selenium),
against ``pitsim app`` started as a user starts it. Skipped only when Chromium is absent
(.ci/run installs it)."""

import json
import subprocess
import sys

import pytest

pytest.importorskip("panel", reason="the app extra is not installed: pip install -e '.[app]'")
pytest.importorskip("selenium", reason="selenium (test extra) is not installed")

from pitsim.app import browser  # noqa: E402

if not browser.chromium_available():
    chromium, chromedriver = browser.chromium_paths()
    pytest.skip(f"chromium ({chromium or 'not found'}) or chromedriver "
                f"({chromedriver or 'not found'}) is missing on PATH and in "
                + ", ".join(browser.KNOWN_FOLDERS) +
                " (apt-get install chromium chromium-driver, or set PITSIM_CHROMIUM and "
                "PITSIM_CHROMEDRIVER)", allow_module_level=True)


def pitsim_run(tmp_path, *args):
    """``pitsim run`` with these arguments; its summary.json and stderr."""
    out = tmp_path / "cli"
    proc = subprocess.run([sys.executable, "-m", "pitsim", "run", *map(str, args), "--out",
                           str(out), "--quiet"], capture_output=True, text=True, timeout=600)
    summary = json.loads((out / "summary.json").read_text()) if proc.returncode == 0 else None
    return proc, summary


def index_deg_s(summary) -> float:
    import math

    return round(math.degrees(summary["metrics"]["yaw_rate_index_rad_s"]), 2)


@pytest.fixture(scope="module")
def app_url():
    with browser.running_app() as (url, _):
        yield url


@pytest.fixture
def downloads(tmp_path):
    folder = tmp_path / "downloads"
    folder.mkdir()
    return folder


@pytest.fixture(scope="module")
def chromium():
    """One headless Chromium for the module's page tests (a start and a stop cost about
    2 s); each test loads the page anew, a session of the app of its own."""
    with browser.chrome() as driver:
        yield driver


@pytest.fixture
def page(app_url, chromium, downloads):
    chromium.execute_cdp_cmd("Page.setDownloadBehavior",
                             {"behavior": "allow", "downloadPath": str(downloads)})
    browser.open_page(chromium, app_url)
    return chromium


def wait_index(driver, previous: float) -> float:
    browser.wait_for(driver, "return textOf('index') !== null && "
                     "parseFloat(textOf('index')) !== arguments[0];", 30, previous)
    return browser.index_shown(driver)


def test_the_page_loads_with_the_papers_nominal_case(page, tmp_path):
    _, summary = pitsim_run(tmp_path)
    assert page.title == "pitsim: PIT explorer"
    assert browser.index_shown(page) == index_deg_s(summary)  # -65.46 deg/s
    assert browser.error_shown(page) == ""
    metrics = browser.run_js(page, "return textOf('metrics');")
    assert "yaw-rate index (post-impact target yaw rate)" in metrics and "deg/s" in metrics
    contacts = browser.run_js(page, "return textOf('contacts');")
    assert "collision_model" in contacts and "compliant" in contacts


def test_typing_a_clearance_shows_the_index_of_pitsim_run(page, tmp_path):
    before = browser.index_shown(page)
    browser.type_value(page, "lateral_clearance", "0.6")
    shown = wait_index(page, before)
    _, summary = pitsim_run(tmp_path, "--set", "lateral_clearance=0.6")
    assert shown == index_deg_s(summary)


def test_a_bad_value_shows_the_cli_error_line(page, tmp_path):
    browser.type_value(page, "lateral_clearance", "-1")
    line = browser.wait_for(page, "return textOf('error');", 30)
    proc, _ = pitsim_run(tmp_path, "--set", "lateral_clearance=-1")
    assert proc.returncode == 2
    assert line == proc.stderr.strip()
    assert "Traceback" not in page.page_source


def test_the_saved_toml_reproduces_the_run(page, tmp_path, downloads):
    before = browser.index_shown(page)
    browser.type_value(page, "steering_rate", "320")
    before = wait_index(page, before)
    browser.type_value(page, "lateral_clearance", "1.05")
    shown = wait_index(page, before)
    browser.click_button(page, "Save scenario TOML")
    saved = browser.wait_download(downloads, "scenario.toml")
    browser.click_button(page, "Download summary.json")
    downloaded = json.loads(browser.wait_download(downloads, "summary.json").read_text())
    proc, summary = pitsim_run(tmp_path, saved)
    assert proc.returncode == 0, proc.stderr
    assert index_deg_s(summary) == shown
    assert summary == downloaded  # every metric, the scenario and every contact


def test_pinning_a_and_changing_b_shows_both(page, tmp_path):
    a = browser.index_shown(page)
    browser.click_button(page, "Pin as A")
    browser.wait_for(page, "return textOf('index-a') !== null;", 30)
    browser.type_value(page, "lateral_clearance", "1.2")
    b = wait_index(page, a)
    assert float(browser.run_js(page, "return textOf('index-a');")) == a
    _, summary = pitsim_run(tmp_path, "--set", "lateral_clearance=1.2")
    assert b == index_deg_s(summary) != a
    metrics = browser.run_js(page, "return textOf('metrics');")
    assert "A (pinned)" in metrics and "B (current)" in metrics
    # both runs are drawn: the pinned paths and outlines hold data in the browser
    sizes = browser.run_js(page, """
return models().filter(m => m.type === 'ColumnDataSource' && 'tx' in m.data)
               .map(m => m.data.tx.length);""")
    assert len(sizes) == 2 and min(sizes) > 100


@pytest.fixture(scope="module")
def study_app(tmp_path_factory):
    from pitsim.studies.grid import Axis, run_grid

    folder = tmp_path_factory.mktemp("studies")
    run_grid([Axis.parse("lateral_clearance=0.4,0.6,1.0")], {"steering_rate": 300},
             folder / "clearance", progress=False)
    with browser.running_app(folder=folder) as (url, _):
        yield url


def test_clicking_a_case_of_a_study_loads_it_into_the_live_run(study_app, tmp_path):
    with browser.chrome() as driver:
        browser.open_page(driver, study_app)
        before = browser.index_shown(driver)
        browser.run_js(driver, "models().find(m => m.type.endsWith('Tabs')).active = 1;")
        browser.click_button(driver, "Open")
        rows = browser.wait_for(driver, """
const table = models().find(m => m.type.endsWith('DataTabulator'));
const rows = table && viewOf(table).el.shadowRoot.querySelectorAll('.tabulator-row');
return rows && rows.length === 3 ? rows : null;""", 30)
        rows[2].click()  # lateral_clearance = 1.0 m
        shown = wait_index(driver, before)
    _, summary = pitsim_run(tmp_path, "--set", "lateral_clearance=1.0", "--set",
                            "steering_rate=300")
    assert shown == index_deg_s(summary)


def test_an_emptied_number_box_shows_the_default_and_takes_what_is_typed_next(page, tmp_path):
    """Emptied, a number box showed NaN, and digits typed after it made "NaN5", which was
    ignored; now it shows the key's default (the run is the default's) and takes them."""
    before = browser.index_shown(page)
    browser.type_value(page, "lateral_clearance", "0.6")
    before = wait_index(page, before)
    browser.empty_value(page, "lateral_clearance")
    default = wait_index(page, before)
    box = browser.input_element(page, "lateral_clearance")
    assert box.get_attribute("value") == "0.8" and browser.error_shown(page) == ""
    _, summary = pitsim_run(tmp_path)
    assert default == index_deg_s(summary)
    browser.type_at_end(page, "lateral_clearance", "5")
    shown = wait_index(page, default)
    _, summary = pitsim_run(tmp_path, "--set", "lateral_clearance=0.85")
    assert shown == index_deg_s(summary)


@pytest.fixture(scope="module")
def choice_study_app(tmp_path_factory):
    """An app whose folder holds a grid over a choice key (side) and a study that is
    removed after the app has started."""
    from pitsim.studies.grid import Axis, run_grid

    folder = tmp_path_factory.mktemp("choice-studies")
    run_grid([Axis.parse("side=left,right")], {}, folder / "a-side", progress=False)
    run_grid([Axis.parse("lateral_clearance=0.7")], {}, folder / "b-gone", progress=False)
    with browser.running_app(folder=folder) as (url, _):
        yield url, folder


def _select_study(driver, name: str) -> None:
    browser.run_js(driver, """
const m = models().find(m => m.type.endsWith('Select') && m.options.some(
  o => Array.isArray(o) && o[1] === arguments[0]));
m.value = m.options.find(o => o[1] === arguments[0])[0];""", name)


def test_open_shows_a_study_over_a_choice_and_says_why_a_study_cannot_open(choice_study_app):
    """Open on the folder selected, a grid over side: its cases, and a risk map with a bar
    per side (the map failed on the names and stayed blank, its error on the other tab).
    Open on a study removed meanwhile: the reason, on the studies tab."""
    url, folder = choice_study_app
    with browser.chrome() as driver:
        browser.open_page(driver, url)
        browser.run_js(driver, "models().find(m => m.type.endsWith('Tabs')).active = 1;")
        browser.click_button(driver, "Open")  # "a-side" is selected
        labels = browser.wait_for(driver, """
const fig = models().find(m => m.type === 'Figure' && m.title && m.title.text.startsWith('Risk'));
const axis = fig && fig.below.find(a => a.major_label_overrides);
return axis && axis.major_label_overrides.size ? [...axis.major_label_overrides.values()] : null;
""", 30)
        assert labels == ["left", "right"]
        assert browser.run_js(driver, "return textOf('study-error');") is None
        assert browser.error_shown(driver) == ""
        import shutil

        shutil.rmtree(folder / "b-gone" / "results.zarr")
        _select_study(driver, "b-gone")
        browser.click_button(driver, "Open")
        line = browser.wait_for(driver, "return textOf('study-error');", 30)
        assert line == (f"error: {folder.resolve() / 'b-gone'}: no results.zarr (not a "
                        "finished pitsim study folder)")
        assert browser.error_shown(driver) == ""


def test_an_uploaded_scenario_file_is_run_as_pitsim_run_runs_it(page, tmp_path):
    scenario = tmp_path / "upload.toml"
    scenario.write_text('speed = "50 mph"\nlateral_clearance = 1.0\nsteering_rate = 300\n')
    before = browser.index_shown(page)
    field = browser.run_js(page, """
const m = models().find(m => m.type.endsWith('FileInput'));
return viewOf(m).el.shadowRoot.querySelector('input[type=file]');""")
    field.send_keys(str(scenario))
    shown = wait_index(page, before)
    _, summary = pitsim_run(tmp_path, scenario)
    assert shown == index_deg_s(summary)
    speed = browser.input_element(page, "speed").get_attribute("value")
    assert float(speed) == 22.352  # the controls show the file's values in their units


def test_a_change_repaints_each_plot_once_with_the_new_index(page, tmp_path):
    """All that a change updates reaches the browser as one message: the new index and one
    repaint of each of the seven plots (a second message or a range recomputed in the browser
    paints them twice; the time it takes is measured in benchmarks/bench_app.py)."""
    browser.set_and_time(page, "lateral_clearance", 0.7)  # the page settles after loading
    change = browser.set_and_time(page, "lateral_clearance", 0.9)
    assert change["ms"] > 0 and change["index_ms"] > 0
    assert change["paints"] == change["plots"] == 7
    _, summary = pitsim_run(tmp_path, "--set", "lateral_clearance=0.9")
    assert browser.index_shown(page) == index_deg_s(summary)
