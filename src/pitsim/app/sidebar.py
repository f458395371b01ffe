"""The sidebar of ``pitsim app``: a control for every scenario key, in groups, and the buttons
to reset, load and save a scenario, download the run's files and pin a run to compare.

The sidebar reports what a person changes (``on_change``) and offers its buttons; the page
(pitsim.app.page) decides what they do."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path

import panel as pn

from pitsim.app.controls import DEFAULT_GROUP, GROUPS, Control, folder_files, toml_text
from pitsim.config import Scenario, unit_of
from pitsim.units import from_si

__all__ = ["DOWNLOADS", "Sidebar"]

# the files of the run shown that the sidebar offers: name -> the button's label
DOWNLOADS = {"scenario.toml": "Save scenario TOML", "summary.json": "Download summary.json",
             "timeseries.csv": "Download timeseries.csv"}


class Sidebar:
    """The controls of one session's page (``widgets``, by scenario key) and its buttons.

    ``on_change(key, value)`` is called with each value a person sets (not with those the
    page shows through ``show``); ``download(name)`` gives the content of a file of
    DOWNLOADS."""

    def __init__(self, controls: dict[str, Control], folder: Path | None,
                 on_change: Callable, download: Callable):
        self.controls = controls
        self.folder = folder
        self.on_change = on_change
        self._syncing = False
        self.widgets = {key: self._widget(c) for key, c in controls.items()}
        self.pin_button = pn.widgets.Button(label="Pin as A", color="primary")
        self.unpin_button = pn.widgets.Button(label="Clear A")
        self.reset_button = pn.widgets.Button(label="Reset to the paper's nominal case")
        self.upload = pn.widgets.FileInput(accept=".toml", multiple=False)
        self.downloads = pn.Column(*[
            pn.widgets.FileDownload(callback=functools.partial(download, name), filename=name,
                                    label=label, sizing_mode="stretch_width",
                                    **({"color": "success"} if name == "scenario.toml" else {}))
            for name, label in DOWNLOADS.items()])
        self.accordion = self._groups()
        self.layout = pn.Column(
            pn.pane.HTML("<b>Scenario</b> (a bare number is in the unit shown; hover the "
                         "(?) for the range)"),
            self.accordion, self.reset_button,
            pn.pane.HTML("<b>Load a scenario TOML</b>"), self.upload, self.downloads,
            pn.pane.HTML("<b>Compare</b>: pin this run as A, then change B"),
            pn.Row(self.pin_button, self.unpin_button), width=340)

    def _widget(self, c: Control):
        tip = f"{c.description}" + (f"; allowed: {c.bounds}" if c.bounds else "") + \
            f"; default {c.default}"
        common = {"label": c.label, "description": tip, "sizing_mode": "stretch_width",
                  "css_classes": [f"key-{c.key}"]}
        if c.kind == "number":
            lower, upper = c.slider_range()
            widget = pn.widgets.EditableFloatSlider(
                start=lower, end=upper, step=c.step(), value=c.default,
                format="0[.][000000]", label=c.label, sizing_mode="stretch_width",
                css_classes=[f"key-{c.key}"])
        elif c.kind == "choice":
            widget = pn.widgets.Select(options=list(c.choices), value=c.default, **common)
        elif c.kind == "file":
            widget = pn.widgets.Select(options=self._file_options(c), value=c.default,
                                       **common)
        elif c.kind == "flag":
            widget = pn.widgets.Checkbox(value=c.default, label=c.label,
                                         css_classes=[f"key-{c.key}"])
        elif c.kind == "integer":
            widget = pn.widgets.IntInput(value=c.default, **common)
        else:
            widget = pn.widgets.TextInput(value=c.default, **common)
        widget.param.watch(functools.partial(self._changed, c.key), "value")
        # Panel waits 50 ms after a browser event for more before it processes them; a run
        # and its redraw take a few ms. Panel 1.9 has no public option for it (value_throttled
        # waits as long), so the class attribute is set per widget; a test checks that it
        # is still Panel's mechanism.
        for part in (widget, getattr(widget, "_slider", None),
                     getattr(widget, "_value_edit", None)):
            if part is not None:
                part._debounce = 0
        return widget

    def _groups(self):
        """The controls in their groups (GROUPS), a number with its range as a tooltip."""
        groups = {}
        for key, c in self.controls.items():
            shown = self.widgets[key]
            if c.kind == "number":  # the slider has no tooltip of its own
                tip = pn.widgets.TooltipIcon(
                    value=f"{c.description}; allowed: {c.bounds}; default {c.default:g} "
                          f"{c.unit}; any value may be typed in the box", width=22)
                shown = pn.Row(shown, tip, sizing_mode="stretch_width")
            groups.setdefault(c.group, []).append(shown)
        order = [g for g in (*GROUPS, DEFAULT_GROUP) if g in groups]
        return pn.Accordion(*[(g, pn.Column(*groups[g], sizing_mode="stretch_width"))
                              for g in order], active=[0], toggle=False,
                            sizing_mode="stretch_width")

    def _file_options(self, c: Control) -> dict:
        options = {name: name for name in c.choices}
        options.update(folder_files(self.folder))
        return options

    def _changed(self, key, event):
        if self._syncing:
            return
        c = self.controls[key]
        if c.kind in ("number", "integer") and (event.new is None or event.new != event.new):
            # an emptied box (None, or NaN from the slider's box) means the key's default, as
            # an emptied TOML box does: the box shows it, instead of "NaN" that a number
            # typed after it would join and be lost in
            self.widgets[key].value = c.default
            return
        self.on_change(key, event.new)

    def show(self, scenario: Scenario, overrides: dict) -> None:
        """Show a scenario in the controls (its keys set as ``overrides``) without reporting
        a change for each of them."""
        self._syncing = True
        try:
            for key, c in self.controls.items():
                widget = self.widgets[key]
                value = getattr(scenario, key)
                if c.kind == "number":
                    unit = unit_of(Scenario.model_fields[key])
                    value = float(f"{from_si(value, unit.input, unit.si):.12g}")
                    if value > widget.end:
                        widget.end = value
                    if value < widget.start:
                        widget.start = value
                elif c.kind == "file":
                    widget.options = {**self._file_options(c), **(
                        {} if value in widget.options.values() else {value: value})}
                elif c.kind == "toml":
                    value = toml_text(overrides[key]) if key in overrides else c.default
                widget.value = value
        finally:
            self._syncing = False
