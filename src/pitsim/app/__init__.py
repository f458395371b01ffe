"""``pitsim app``: the PIT in the browser (Panel/Bokeh). Controls for every scenario key
(pitsim.app.controls), the live views of a run (views, page), finished studies (studies) and
the local server (server). Needs the ``app`` extra: ``pip install "pitsim[app]"``."""
