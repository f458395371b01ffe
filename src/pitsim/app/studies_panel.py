"""The studies panel of ``pitsim app``: a finished grid or Monte Carlo study inside the app's
folder, as a risk map, histograms and its table of cases; a case clicked is loaded into the
live run (by the page, through ``on_case``)."""

from __future__ import annotations

import html
from collections.abc import Callable
from pathlib import Path

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource
from bokeh.plotting import figure

from pitsim.app.controls import Control
from pitsim.app.guard import guarded
from pitsim.app.studies import SHOWN, open_study, study_folders
from pitsim.config import ConfigError

__all__ = ["StudiesPanel"]


class StudiesPanel:
    """The studies found in ``folder``, the one opened (``study``) and its views.

    ``on_case(case)`` loads a case of the open study into the live run. A failure shows as
    the panel's own error line, where the person who clicked looks (the live panel's is on
    the other tab)."""

    def __init__(self, folder: Path | None, controls: dict[str, Control], on_case: Callable):
        self.folder = folder
        self.controls = controls
        self.on_case = on_case
        self.study = None
        self._syncing = False
        found = study_folders(self.folder)
        options = {str(p.relative_to(self.folder)) if p != self.folder else ".": str(p)
                   for p in found}
        self.study_select = pn.widgets.Select(label="study folder", options=options, width=360)
        self.study_open = pn.widgets.Button(label="Open", color="primary", width=90)
        self.study_open.on_click(self._open_study)
        self.study_info = pn.pane.HTML(
            "" if self.folder else "Start the app with <code>pitsim app --folder DIR</code> "
            "to open the grid and Monte Carlo studies inside DIR.", sizing_mode="stretch_width")
        self.error = pn.pane.HTML("", sizing_mode="stretch_width", styles={"color": "#b00"})
        if self.folder and not found:
            self.study_info.object = (f"No finished study (a folder with results.zarr) in "
                                      f"{html.escape(str(self.folder))}.")
        self.risk_x = pn.widgets.Select(label="risk map x", width=220)
        self.risk_y = pn.widgets.Select(label="risk map y", width=220)
        for w in (self.risk_x, self.risk_y):
            w.param.watch(self._risk_changed, "value")
        self.risk_pane = pn.pane.Bokeh(None, sizing_mode="stretch_width")
        self.hist_pane = pn.Row(sizing_mode="stretch_width", min_height=230)
        self.case_table = pn.widgets.Tabulator(None, disabled=True, selectable=1,
                                               pagination="remote", page_size=15,
                                               show_index=False, sizing_mode="stretch_width")
        self.case_table.on_click(self._case_clicked)
        self.layout = pn.Column(
            pn.Row(self.study_select, self.study_open), self.error, self.study_info,
            pn.Row(self.risk_x, self.risk_y), self.risk_pane, self.hist_pane,
            pn.pane.HTML("<b>Cases</b>: click a row to load it into the live run"),
            self.case_table, sizing_mode="stretch_width")

    def show_error(self, message: str) -> None:
        """Show ``message`` as the panel's error line ("" clears it)."""
        self.error.object = "".join(f"<div data-testid='study-error'>error: "
                                    f"{html.escape(line)}</div>" for line in message.splitlines())

    @guarded
    def _open_study(self, _event=None):
        if not self.study_select.value:
            raise ConfigError("no study folder selected")
        self.open_study(Path(self.study_select.value))

    def open_study(self, path: Path) -> None:
        """Open the study in ``path`` (inside the app's folder) and show it."""
        import pandas as pd

        path = Path(path).resolve()
        if self.folder is None or not path.is_relative_to(self.folder):
            raise ConfigError(f"{path}: studies open only inside --folder")
        study = open_study(path)
        self.study = study
        columns = {"case": np.arange(study.n)}
        for key in study.keys:
            c = self.controls.get(key)
            values = study.inputs[key]
            columns[c.label if c else key] = np.round(values, 6) if values.dtype.kind == "f" \
                else values
        for name, label, factor in SHOWN:
            columns[label] = np.round(study.metrics[name] * factor, 2)  # shown, not used
        spin = study.metrics["spin_out"]
        columns["spun out"] = np.where(np.isnan(spin), "", np.where(spin > 0, "yes", "no"))
        columns["error"] = study.error
        self.case_table.value = pd.DataFrame(columns)
        text = f"<b>{study.kind}</b> study of {study.n} cases over {', '.join(study.keys)}"
        if study.base:
            text += f"; fixed: {html.escape(str(study.base))}"
        ok = ~np.isnan(spin)
        text += f"; {int(ok.sum())} with a result, P(spin-out) = {np.mean(spin[ok]):.3f}" \
            if ok.any() else ""
        stats = study.statistics
        if stats:
            p = stats["p_spin_out"]
            text += f" (95 % CI {p['ci95'][0]:.3f}-{p['ci95'][1]:.3f}, statistics.json)"
        self.study_info.object = text
        numeric = [k for k in study.keys if study.inputs[k].dtype.kind in "fi"] or study.keys
        self._syncing = True
        self.risk_x.options = study.keys
        self.risk_y.options = study.keys
        self.risk_x.value = numeric[0]
        self.risk_y.value = numeric[1] if len(numeric) > 1 else numeric[0]
        self._syncing = False
        self._risk_map()
        self._histograms()
        self.show_error("")

    @guarded
    def _risk_changed(self, _event):
        if not self._syncing and self.study is not None:
            self._risk_map()

    def _label(self, key):
        c = self.controls.get(key)
        return c.label if c else key

    def _axis(self, key, cells):
        """A key's cells on the risk map: (centres, width, tick labels or None); a choice's
        names sit at 0, 1, 2, ..."""
        if self.study.inputs[key].dtype.kind not in "fi":
            return np.arange(len(cells), dtype=float), 1.0, {i: str(c) for i, c in
                                                            enumerate(cells)}
        if self.study.binned(key):
            return 0.5 * (cells[1:] + cells[:-1]), cells[1] - cells[0], None
        return cells, np.min(np.diff(cells)) if len(cells) > 1 else 1.0, None

    @staticmethod
    def _label_ticks(axis, centres, labels):
        if labels:
            axis.ticker = list(centres)
            axis.major_label_overrides = labels

    def _risk_map(self):
        study = self.study
        kx, ky = self.risk_x.value, self.risk_y.value
        fig = figure(height=330, width=560, title="Risk map: share of cases that spin out",
                     x_axis_label=self._label(kx), y_axis_label=self._label(ky),
                     tools="hover,save", tooltips=[("P(spin-out)", "@p{0.00}")])
        xv, yv, p = study.spin_out_probability(kx, ky)
        x, w, x_labels = self._axis(kx, xv)
        self._label_ticks(fig.xaxis, x, x_labels)
        if kx == ky:
            fig.y_range.start = 0
            fig.y_range.end = 1
            fig.yaxis.axis_label = "P(spin-out)"
            fig.vbar(x=x, top=np.diagonal(p), width=0.8 * w, color="#8c2d04")
        else:
            y, h, y_labels = self._axis(ky, yv)
            self._label_ticks(fig.yaxis, y, y_labels)
            gx, gy = np.meshgrid(x, y, indexing="ij")
            from bokeh.models import ColorBar, LinearColorMapper
            from bokeh.palettes import Magma256

            mapper = LinearColorMapper(palette=list(reversed(Magma256)), low=0, high=1,
                                       nan_color="#eeeeee")
            source = ColumnDataSource({"x": gx.ravel(), "y": gy.ravel(), "p": p.ravel()})
            fig.rect("x", "y", width=w, height=h, source=source,
                     fill_color={"field": "p", "transform": mapper}, line_color="white")
            fig.add_layout(ColorBar(color_mapper=mapper, title="P(spin-out)"), "right")
        self.risk_pane.object = fig

    def _histograms(self):
        figs = []
        for name, label, factor in SHOWN:
            values = self.study.metrics[name] * factor
            values = values[~np.isnan(values)]
            fig = figure(height=220, width=300, x_axis_label=label, y_axis_label="cases",
                         toolbar_location=None)
            if len(values):
                counts, edges = np.histogram(values, bins=min(40, max(5, len(values) // 5)))
                fig.quad(left=edges[:-1], right=edges[1:], bottom=0, top=counts,
                         fill_color="#4c72b0", line_color="white")
            figs.append(pn.pane.Bokeh(fig))
        self.hist_pane.objects = figs

    @guarded
    def _case_clicked(self, event):
        self.on_case(int(self.case_table.value["case"].iloc[event.row]))
