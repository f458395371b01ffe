"""Drive ``pitsim app`` in a real headless Chromium (Debian's chromium and chromedriver,
through selenium): used by the browser tests, the latency benchmark and the README
screenshot. Nothing here downloads a browser.

The page is a Bokeh document; widgets render inside shadow roots, so elements are found
through the document's models (each control carries the CSS class ``key-NAME``) and their
views, the way Bokeh itself maps models to DOM elements.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "CHROMEDRIVER_NAMES",
    "CHROMIUM_NAMES",
    "KNOWN_FOLDERS",
    "FLAGS",
    "JS_HELPERS",
    "chrome",
    "chromium_available",
    "chromium_paths",
    "click_button",
    "empty_value",
    "error_shown",
    "free_port",
    "index_shown",
    "input_element",
    "open_page",
    "run_js",
    "running_app",
    "set_and_time",
    "type_at_end",
    "type_value",
    "wait_download",
    "wait_for",
]

# Chromium and its driver: PITSIM_CHROMIUM / PITSIM_CHROMEDRIVER if set, else the first of
# these names on PATH, else in the folders where distributions put them (Debian's chromium
# and chromium-driver, Ubuntu's snap, Fedora's chromium-headless)
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMEDRIVER_NAMES = ("chromedriver", "chromium.chromedriver")
KNOWN_FOLDERS = ("/usr/bin", "/usr/lib/chromium", "/usr/lib64/chromium-browser", "/snap/bin")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1600,1500")

# JavaScript run in the page: find a model, its view and the elements inside its shadow root
JS_HELPERS = r"""
const doc = Bokeh.documents[0];
const models = () => [...doc.all_models];
const viewOf = (model) => {
  const search = (view) => {
    if (view.model === model) return view;
    for (const child of (view.child_views || [])) {
      const found = search(child);
      if (found) return found;
    }
    return null;
  };
  for (const root of Object.values(Bokeh.index)) {
    const found = search(root);
    if (found) return found;
  }
  return null;
};
const descendants = (model) => {
  const out = [model];
  for (const child of (model.children || [])) out.push(...descendants(child));
  return out;
};
const control = (key) => models().find(m => (m.css_classes || []).includes('key-' + key));
const valueModel = (key) => descendants(control(key)).find(
  m => m.type === 'Spinner' || m.type === 'TextInput' || m.type === 'Select'
       || m.type === 'NumericInput' || m.type.endsWith('Checkbox'));
const htmlWith = (testid) => {
  for (const m of models()) {
    if (typeof m.text !== 'string' || !m.text.includes(testid)) continue;
    const view = viewOf(m);
    const el = view && view.el.shadowRoot &&
      view.el.shadowRoot.querySelector('[data-testid="' + testid + '"]');
    if (el) return el;
  }
  return null;
};
const textOf = (testid) => { const el = htmlWith(testid); return el ? el.textContent : null; };
"""


def _find(variable: str, names: tuple[str, ...]) -> str | None:
    given = os.environ.get(variable)
    if given:
        return given if Path(given).is_file() else None
    for name in names:
        found = shutil.which(name)
        if found:
            return found
    for folder in KNOWN_FOLDERS:
        for name in names:
            if os.access(Path(folder) / name, os.X_OK):
                return str(Path(folder) / name)
    return None


def chromium_paths() -> tuple[str | None, str | None]:
    """(chromium, chromedriver): where they are found, None for one that is not."""
    return (_find("PITSIM_CHROMIUM", CHROMIUM_NAMES),
            _find("PITSIM_CHROMEDRIVER", CHROMEDRIVER_NAMES))


def chromium_available() -> bool:
    return None not in chromium_paths()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def running_app(folder: Path | None = None, port: int | None = None, timeout: float = 180):
    """``pitsim app --no-browser`` in a subprocess; yields (url, process). On exit it sends
    Ctrl-C (SIGINT) and waits for the server to stop."""
    port = port or free_port()
    cmd = [sys.executable, "-m", "pitsim", "app", "--no-browser", "--port", str(port)]
    if folder is not None:
        cmd += ["--folder", str(folder)]
    url = f"http://127.0.0.1:{port}/"
    with tempfile.TemporaryFile("w+") as log:  # a pipe could fill up and stall the server
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True,
                                stdin=subprocess.DEVNULL, env={**os.environ, "COLUMNS": "200"},
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        try:
            deadline = time.monotonic() + timeout
            while True:
                if proc.poll() is not None:
                    log.seek(0)
                    raise RuntimeError(f"pitsim app exited: {log.read()}")
                try:  # the first page of a session is built while it is asked for: seconds
                    # on a loaded machine, so each try waits for it rather than asking again
                    with urllib.request.urlopen(url, timeout=60) as response:
                        if response.status == 200:
                            break
                except OSError:
                    pass
                if time.monotonic() > deadline:
                    raise RuntimeError("pitsim app did not start")
                time.sleep(0.5)
            yield url, proc
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


@contextmanager
def chrome(download_dir: Path | None = None):
    """A headless Chromium driven by chromedriver, with a fresh profile."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium, chromedriver = chromium_paths()
    profile = tempfile.mkdtemp(prefix="pitsim-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    driver = webdriver.Chrome(service=Service(chromedriver), options=options)
    try:
        if download_dir is not None:
            driver.execute_cdp_cmd("Page.setDownloadBehavior",
                                   {"behavior": "allow", "downloadPath": str(download_dir)})
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def run_js(driver, body: str, *args):
    return driver.execute_script(JS_HELPERS + body, *args)


def open_page(driver, url: str, timeout: float = 60) -> None:
    """Load the page and wait until the first run's index is shown."""
    driver.get(url)
    wait_for(driver, "return textOf('index') !== null;", timeout)


def wait_for(driver, condition_js: str, timeout: float = 30, *args):
    """Poll a JavaScript condition (with the helpers) until it returns something truthy."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            value = run_js(driver, condition_js, *args)
        except Exception:  # noqa: BLE001 - the document may still be loading
            value = None
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"page condition not met: {condition_js}")
        time.sleep(0.1)


def index_shown(driver) -> float:
    """The yaw-rate index the page shows [deg/s]."""
    return float(run_js(driver, "return textOf('index');"))


def error_shown(driver) -> str:
    return run_js(driver, "return textOf('error') || '';")


def input_element(driver, key: str):
    """The DOM input element of a control (inside its shadow root)."""
    return run_js(driver, "return viewOf(valueModel(arguments[0])).input_el;", key)


def type_value(driver, key: str, text: str) -> None:
    """Type a value into a control as a person does: select all, type, Enter."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    element = input_element(driver, key)
    element.click()  # then keys to the focused box (element.send_keys moves the caret)
    ActionChains(driver).key_down(Keys.CONTROL).send_keys("a").key_up(Keys.CONTROL) \
        .send_keys(text).send_keys(Keys.ENTER).perform()


def empty_value(driver, key: str) -> None:
    """Empty a control's box as a person does: select all, delete, leave it (Tab)."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    input_element(driver, key).click()
    ActionChains(driver).key_down(Keys.CONTROL).send_keys("a").key_up(Keys.CONTROL) \
        .send_keys(Keys.BACKSPACE).send_keys(Keys.TAB).perform()


def type_at_end(driver, key: str, text: str) -> None:
    """Type after what a control's box shows, and Enter."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    input_element(driver, key).click()
    ActionChains(driver).send_keys(Keys.END).send_keys(text).send_keys(Keys.ENTER).perform()


def set_and_time(driver, key: str, value, timeout_ms: float = 10000,
                 quiet_ms: float = 250) -> dict:
    """Change a control in the browser as its input box does on Enter (its DOM ``change``
    event) and time, on the browser's clock, until the page shows the new run: the index text
    has changed and every Bokeh plot that repainted after the change has put its last paint
    on screen (the animation frame after it). The page then stays ``quiet_ms`` without a
    repaint, so that a late paint is counted, not missed.

    Returns {"ms": change -> updated page, "index_ms": change -> frame showing the new index,
    "paints": plot repaints after the change, "plots": plots that repainted}; ms is -1 on a
    timeout."""
    return driver.execute_async_script(JS_HELPERS + r"""
const [key, value, timeout, quiet, done] = arguments;
const plots = [];
const walk = (view) => {
  if (view.repainted !== undefined && view.model.type.endsWith('Figure')) plots.push(view);
  for (const child of (view.child_views || [])) walk(child);
};
for (const root of Object.values(Bokeh.index)) walk(root);
let paints = 0, lastFrame = null, indexFrame = null;
const painted = new Set();
const onPaint = function () {
  paints += 1; painted.add(this);
  requestAnimationFrame(() => { lastFrame = performance.now(); });
};
const slots = plots.map((view) => { const slot = onPaint.bind(view);
                                    view.repainted.connect(slot); return [view, slot]; });
const finish = (ms) => {
  for (const [view, slot] of slots) view.repainted.disconnect(slot);
  done({ms, index_ms: indexFrame === null ? -1 : indexFrame - t0, paints,
        plots: painted.size});
};
const before = textOf('index');
const input = viewOf(valueModel(key)).input_el;
input.value = String(value);
const t0 = performance.now();
input.dispatchEvent(new Event('change'));
const poll = () => {
  const now = performance.now();
  if (indexFrame === null && textOf('index') !== before) indexFrame = now;
  const end = Math.max(indexFrame ?? Infinity, lastFrame ?? 0);
  if (indexFrame !== null && now - Math.max(end, indexFrame) > quiet) {
    finish(end - t0);
  } else if (now - t0 > timeout) {
    finish(-1);
  } else {
    requestAnimationFrame(poll);
  }
};
requestAnimationFrame(poll);
""", key, value, timeout_ms, quiet_ms)


def click_button(driver, label: str) -> None:
    """Click the button with this label."""
    element = run_js(driver, """
const m = models().find(m => m.label === arguments[0]);
const view = viewOf(m);
return view.button_el || view.el.shadowRoot.querySelector('button');
""", label)
    element.click()


def wait_download(folder: Path, name: str, timeout: float = 20) -> Path:
    """A finished download of that name (Chromium writes .crdownload first)."""
    deadline = time.monotonic() + timeout
    stem, suffix = os.path.splitext(name)
    pattern = re.compile(re.escape(stem) + r"( \(\d+\))?" + re.escape(suffix) + "$")
    while time.monotonic() < deadline:
        done = [p for p in Path(folder).iterdir() if pattern.match(p.name)]
        if done:
            return max(done, key=lambda p: p.stat().st_mtime)
        time.sleep(0.1)
    raise TimeoutError(f"no download {name} in {folder}")
