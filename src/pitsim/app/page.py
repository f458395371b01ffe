"""The page of ``pitsim app`` (Panel on a Bokeh server): one ``Explorer`` per browser session.

The page composes three parts and connects them: the sidebar (pitsim.app.sidebar: the
controls and buttons), the live panel (pitsim.app.live: the run shown and a pinned run) and
the studies panel (pitsim.app.studies_panel). The Explorer keeps the scenario as set (the
CLI's ``--set`` overrides), validates and simulates it as ``pitsim run`` does and hands the
run to the live panel. Every callback goes through ``guarded`` (pitsim.app.guard) so that no
traceback ever reaches the page."""

from __future__ import annotations

import io
import math
import tempfile
import tomllib
from pathlib import Path

import panel as pn

from pitsim.app.controls import build_controls, check_files, parse_toml_text, scenario_toml
from pitsim.app.guard import guarded
from pitsim.app.live import STYLE, LivePanel
from pitsim.app.sidebar import Sidebar
from pitsim.app.studies_panel import StudiesPanel
from pitsim.app.views import RunView
from pitsim.config import ConfigError, load_scenario
from pitsim.simulation import simulate

__all__ = ["Explorer"]


class Explorer:
    """One session's page: the scenario as set, the live run and the studies."""

    def __init__(self, folder: Path | None = None):
        self.folder = Path(folder).resolve() if folder else None
        self.controls = build_controls()
        self.overrides: dict = {}  # the keys set, as given (the CLI's --set overrides)
        self.live = LivePanel()
        self.sidebar = Sidebar(self.controls, self.folder, self._changed, self._download)
        self.studies = StudiesPanel(self.folder, self.controls, self.load_case)
        self.sidebar.reset_button.on_click(self._reset)
        self.sidebar.upload.param.watch(self._uploaded, "value")
        self.sidebar.pin_button.on_click(self.live.pin)
        self.sidebar.unpin_button.on_click(self.live.unpin)
        self.layout = pn.Column(
            pn.pane.HTML("<h2 style='margin:4px 0'>pitsim: the PIT maneuver, live</h2>"
                         "Zhou, Lu &amp; Peng's PIT model. Change any key on the left: the "
                         "maneuver is simulated again at once. Target blue, pursuer red, "
                         "contacts orange.", sizing_mode="stretch_width"),
            pn.Tabs(("Live run", pn.Row(self.sidebar.layout, self.live.layout,
                                        sizing_mode="stretch_width")),
                    ("Studies", self.studies.layout), dynamic=False),
            sizing_mode="stretch_width", stylesheets=[STYLE])
        self.tabs = self.layout[1]
        self.rerun()
        pn.state.onload(self._loaded)

    @guarded
    def _loaded(self):
        """Once the page is shown: send each text pane once more. Panel sends a pane's style
        sheets again with its first update in a session, and the browser then lays the
        whole page out anew (seconds on a loaded machine); here, not at the first change."""
        for pane in self.live.text_panes():
            pane.param.trigger("object")

    def show_error(self, message: str) -> None:
        """Show ``message`` as the page's error line ("" clears it)."""
        self.live.show_error(message)

    # --- the scenario ----------------------------------------------------------------------

    @guarded
    def _changed(self, key, value):
        c = self.controls[key]
        given = value
        if c.kind == "toml":
            value = parse_toml_text(key, value) if value.strip() else None
        if given == c.default or value is None:
            self.overrides.pop(key, None)
        else:
            self.overrides[key] = value
        self.rerun()

    def set_overrides(self, overrides: dict, file_name: str | None = None) -> None:
        """Replace the scenario by these overrides: a study's case, or the content of a
        loaded scenario file (validated as ``pitsim run FILE`` validates it)."""
        overrides = check_files(overrides, self.controls, self.folder)
        scenario = load_scenario(None, overrides) if file_name is None \
            else self._load_file_text(file_name, overrides)
        self.overrides = dict(overrides)
        self.sidebar.show(scenario, self.overrides)
        self.rerun()

    def _load_file_text(self, name: str, data: dict):
        """Validate a loaded scenario file the way ``pitsim run FILE`` does."""
        import tomli_w

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / Path(name).name
            path.write_text(tomli_w.dumps(data))
            try:
                return load_scenario(path)
            except ConfigError as exc:
                raise ConfigError(str(exc).replace(str(path), Path(name).name)) from None

    @guarded
    def rerun(self) -> None:
        """Validate the overrides as the CLI does, simulate, and show the run."""
        scenario = load_scenario(None, check_files(self.overrides, self.controls, self.folder))
        result = simulate(scenario)
        self.live.show(RunView.of(result), self.overrides)

    @guarded
    def _reset(self, _event=None):
        self.set_overrides({})

    def load_case(self, case: int) -> None:
        """Load case ``case`` of the open study into the live run."""
        self.set_overrides(self.studies.study.case_overrides(case))
        self.tabs.active = 0

    # --- in and out ----------------------------------------------------------------------

    @guarded
    def _uploaded(self, event):
        if not event.new:
            return
        self.load_toml(event.new, self.sidebar.upload.filename or "scenario.toml")

    @guarded
    def load_toml(self, content: bytes, name: str) -> None:
        """Load a scenario file's content as ``pitsim run FILE`` would read it."""
        try:
            data = tomllib.loads(content.decode())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{name}: not a valid TOML file ({exc})") from None
        self.set_overrides(data, file_name=name)

    def scenario_text(self) -> str:
        """The scenario of the run shown, as a TOML file that ``pitsim run`` reproduces."""
        return scenario_toml(self.live.run_overrides, note=self._index_note())

    def _index_note(self) -> str:
        if self.live.view is None:
            return ""
        m = self.live.view.result.metrics
        return (f"yaw-rate index {math.degrees(m.yaw_rate_index_rad_s):.2f} deg/s, heading "
                f"change {math.degrees(m.heading_change_rad):.1f} deg")

    def _download(self, name: str):
        """The file ``name`` of the run shown (sidebar.DOWNLOADS), for its button."""
        if name == "scenario.toml":
            return io.StringIO(self.scenario_text())
        return io.BytesIO(self._written(name))

    def _written(self, name: str) -> bytes:
        """The file exactly as ``pitsim run`` writes it, through its own writers."""
        from pitsim.tables import write_json, write_table

        result = self.live.view.result
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / name
            if name == "summary.json":
                write_json(path, result.summary())
            else:
                path = write_table(result.timeseries(), path)
            return path.read_bytes()
