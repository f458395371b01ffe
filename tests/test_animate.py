"""The animation: a GIF with one frame per interval, showing the run."""

import numpy as np
from PIL import Image

from pitsim import Scenario, simulate
from pitsim.animate import animate_run


def test_animation_has_a_frame_per_interval_and_moves(tmp_path):
    result = simulate(Scenario(duration_after_contact=0.6))
    path = animate_run(result, tmp_path / "run.gif", frame_interval=0.2)
    frames = len(np.arange(result.scenario.steer_start - 0.3, result.time[-1] + 1e-9, 0.2))
    with Image.open(path) as gif:
        assert gif.n_frames == frames
        first = np.asarray(gif.convert("RGB"), dtype=float)
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"), dtype=float)
    assert np.abs(first - last).mean() > 0.5  # the cars moved
