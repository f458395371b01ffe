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


def test_a_long_run_is_followed_and_keeps_the_target_in_view(tmp_path):
    """An ESC-study run drives about 100 m: the view follows the target (FOLLOW_WIDTH wide)
    instead of shrinking the cars to a few pixels. The target is drawn in every frame: its
    blue fill is present in the first and the last frame alike."""
    from pitsim.animate import FOLLOW_WIDTH
    from pitsim.studies.esc import esc_scenario

    result = simulate(esc_scenario("mild", "on", pursuer="release"))
    shown = result.time >= result.scenario.steer_start - 0.3
    assert np.ptp(result.target.X[shown]) > 1.5 * FOLLOW_WIDTH
    path = animate_run(result, tmp_path / "long.gif", frame_interval=0.5, label="mild, ESC on")

    def blue_pixels(frame):
        rgb = np.asarray(frame.convert("RGB"), dtype=int)
        return int(((rgb[..., 2] > rgb[..., 0] + 40) & (rgb[..., 2] > 150)).sum())

    with Image.open(path) as gif:
        first = blue_pixels(gif)
        gif.seek(gif.n_frames - 1)
        last = blue_pixels(gif)
    assert first > 300 and last > 0.5 * first  # the car stays as large as it started
