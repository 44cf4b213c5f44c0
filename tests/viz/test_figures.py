"""PNG, RGB array and GIF of an episode."""

from __future__ import annotations

import pytest
from matplotlib import animation
from PIL import Image, ImageSequence

from marine_rl.viz import animate_episode, plot_episode, render_rgb


def test_png_and_gif_of_an_episode(episode, tmp_path):
    scenario, rollout, extras = episode
    png, gif = tmp_path / f"{scenario}.png", tmp_path / f"{scenario}.gif"
    fig = plot_episode(rollout, scenario, png, dpi=80, **extras)
    assert fig.axes and fig.axes[0].get_xlabel().startswith("y (east)")
    assert fig.axes[0].get_title().startswith(scenario)
    assert len(fig.axes) == (2 if scenario == "collision" else 1)  # the closest-approach panel
    with Image.open(png) as im:
        im.verify()
    with Image.open(png) as im:
        assert im.format == "PNG" and 300 <= min(im.size) and max(im.size) <= 2000
    assert 5_000 < png.stat().st_size < 1_500_000
    animate_episode(rollout, scenario, gif, dpi=50, size=4.0, **extras)
    with Image.open(gif) as im:
        assert im.format == "GIF"
        frames = sum(1 for _ in ImageSequence.Iterator(im))
    assert frames == rollout.shape[-1] + 1 > 1  # the start, then one frame per step
    assert gif.stat().st_size < 1_500_000


def test_scenario_is_only_a_label(episode, tmp_path):
    scenario, rollout, extras = episode
    fig = plot_episode(rollout, path=tmp_path / "x.png", dpi=40, **extras)
    title = fig.axes[0].get_title()
    assert not title.startswith(scenario) and f"{rollout.shape[-1]} steps" in title
    image = render_rgb(rollout, **extras)
    assert image.dtype.name == "uint8" and image.ndim == 3 and image.shape[-1] == 3
    assert animate_episode(rollout, path=tmp_path / "x.gif", dpi=30, size=2.0, **extras).is_file()


def test_bad_input(episode, tmp_path):
    scenario, rollout, extras = episode
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        animate_episode(rollout, scenario, tmp_path / "x.avi", **extras)
    with pytest.raises(ValueError, match="path"):
        animate_episode(rollout, scenario, **extras)
    if not animation.writers.is_available("ffmpeg"):
        with pytest.raises(RuntimeError, match="ffmpeg"):
            animate_episode(rollout, scenario, tmp_path / "x.mp4", **extras)
        assert not (tmp_path / "x.mp4").exists()
