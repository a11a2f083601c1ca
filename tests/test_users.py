"""Faults users reported: silent long steps, misleading --help defaults, the benchmark's
robustness figure, unreadable videos."""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import imageio.v3
import numpy as np
import pytest
import torch
from matplotlib.collections import LineCollection
from scipy.stats import binomtest

from legged_envs import baselines
from legged_envs.rollout import run_episode
from legged_envs.train import (
    benchmark,
    benchmark_report,
    benchmark_speed,
    compare,
    dataset,
    evaluate,
    play,
    stats,
    sweep,
    tune,
)
from legged_envs.train import train as tr
from legged_envs.train import video as video_module

torch.set_num_threads(1)


# ------------------------------------------------------------------ 1. progress lines
def test_legged_evaluate_says_so_before_it_renders_the_video(tmp_path, capfd, monkeypatch):
    output = tmp_path / "experts"
    seen_before = []

    def record(*args, **kwargs):  # what had been printed when the rendering starts
        seen_before.append(capfd.readouterr().err)
        return video_module.record_video(*args, **kwargs)

    monkeypatch.setattr(evaluate, "record_video", record)
    argv = ["--env", "RaibertHopper-v0", "--seeds", "0", "--commands", "1", "--seconds", "6", "--no-paper"]
    assert evaluate.main([*argv, "--video-seconds", "0.2", "--output", str(output)]) == 0
    video = output / "RaibertHopper-v0_expert.mp4"
    assert (
        seen_before
        and f"legged-evaluate: rendering 0.2 s of RaibertHopper-v0 expert video -> {video}" in (seen_before[0])
    )
    frame = next(imageio.v3.imiter(video))
    assert frame.shape == (video_module.VIDEO_SIZE[1], video_module.VIDEO_SIZE[0], 3) == (480, 640, 3)


def test_bc_init_prints_what_it_records_and_each_epoch(tmp_path, capsys):
    argv = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--timesteps", "64", "--n-envs", "1"]
    argv += ["--output", str(tmp_path / "run"), "--eval-freq", "0", "--no-progress-bar"]
    argv += ["--set", "policy_kwargs=dict(net_arch=[8])", "n_steps=64", "batch_size=64", "n_epochs=1"]
    argv += ["--bc-init", "--bc-steps", "100", "--bc-epochs", "2", "--env-kwargs", "max_episode_steps=50"]
    assert tr.main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "legged-train: recording 100 expert steps for behaviour cloning" in lines
    epochs = [line for line in lines if line.startswith("cloning: epoch ")]
    assert [line.split(",")[0] for line in epochs] == ["cloning: epoch 1/2", "cloning: epoch 2/2"]
    assert all(float(line.split("loss ")[1]) >= 0 for line in epochs)
    assert lines.index("legged-train: recording 100 expert steps for behaviour cloning") < lines.index(epochs[0])


# ------------------------------------------------------------------ 2. --help defaults
#: (program, its parser, its main) of every command whose --help is checked
PROGRAMS = [
    ("legged-train", tr.build_parser, tr.main),
    ("legged-evaluate", evaluate.build_parser, evaluate.main),
    ("legged-benchmark", benchmark.build_parser, benchmark.main),
    ("legged-sweep", sweep.build_parser, sweep.main),
    ("legged-dataset", dataset.build_parser, dataset.main),
    ("legged-play", play.build_parser, play.main),
    ("legged-compare", compare.build_parser, compare.main),
    ("legged-tune", tune.build_parser, tune.main),
    ("python -m legged_envs.train.benchmark_speed", benchmark_speed.build_parser, benchmark_speed.main),
]


def misleading_switches(parser: argparse.ArgumentParser, help_text: str) -> list[str]:
    """The switches (flags that take no value: store_true / store_false / store_const) whose
    entry in ``help_text`` shows a default: "(default: False)" on ``--no-x`` reads as "x is off"."""
    squeezed = "".join(help_text.split())  # line breaks fall anywhere, hyphens included
    bad = []
    for action in parser._actions:
        if action.nargs != 0 or isinstance(action, argparse._HelpAction) or action.help == argparse.SUPPRESS:
            continue
        entry = "".join((", ".join(action.option_strings) + (action.help or "")).split())
        assert entry in squeezed, f"{action.option_strings} not found in the help"
        after = squeezed[squeezed.index(entry) + len(entry) :]
        if after.startswith("(default:"):
            bad.append(action.option_strings[-1])
    return bad


def test_the_switch_check_catches_a_misleading_default():
    parser = argparse.ArgumentParser(formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--no-x", dest="x", action="store_false", help="turn x off")
    parser.add_argument("--y", action="store_true", help="turn y on")
    parser.add_argument("--n", type=int, default=3, help="a number")
    assert misleading_switches(parser, parser.format_help()) == ["--no-x", "--y"]


@pytest.mark.parametrize(("prog", "build_parser", "main"), PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_help_shows_no_default_of_a_switch(prog, build_parser, main, capsys):
    try:
        code = main(["--help"])
    except SystemExit as exc:  # argparse's exit, where main does not catch it (legged-train does)
        code = exc.code
    assert code in (0, None)
    help_text = capsys.readouterr().out
    assert help_text.startswith(f"usage: {prog}")
    assert misleading_switches(build_parser(), help_text) == []
    assert "(default: True)" not in help_text and "(default: False)" not in help_text


# ------------------------------------------------------------------ 3. the robustness figure
def fake_results(n_sweeps: int = 6) -> dict:
    groups = {"expert": 3, "PPO residual": 2, "PPO scratch": 2}
    curves = {
        f"sweep {k}": {
            "keyword": "mass_scale",
            "levels": [1.0, 1.25, 1.5],
            "unit": "x nominal",
            "success": {"expert": [1.0, 2 / 3, 1 / 3], "PPO residual": [1.0, 0.5, 0.0], "PPO scratch": [0.5, 0.0, 0.0]},
        }
        for k in range(n_sweeps)
    }
    entry = {"mean": [1.0, 0.5, 1.5], "iqm": [1.0, 0.5, 1.5], "runs": 2}
    env = {
        "mass": 10.0,
        "summary": {g: {k: entry for k, _, _ in benchmark_report.METRICS} for g in groups},
        "episodes": {g: [{"survived": True}] * n for g, n in groups.items()},
        "probability_of_improvement_over_expert": {},
        "zero_residual_equals_expert": True,
        "robustness": curves,
        "learning_curves": {
            "expert_return": 1.0,
            "runs": [{"group": "PPO scratch", "steps": [0, 1], "returns": [0, 1], "wall_minutes": [0, 1]}],
        },
        "gaits": [],
        "extra": None,
    }
    return {
        "command": "legged-benchmark",
        "elapsed_minutes": 1.0,
        "settling_time": 5.0,
        "settings": {"seeds": [0, 1], "episodes": 1, "seconds": 6.0},
        "traces": "traces.npz",
        "environments": {"RaibertHopper-v0": env},
    }


def test_wilson_interval_of_two_in_three_is_scipys():
    ci = binomtest(2, 3).proportion_ci(confidence_level=0.95, method="wilson")
    assert stats.wilson_interval(2, 3) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert stats.wilson_interval(2, 3) == pytest.approx((0.2077, 0.9385), abs=1e-4)
    assert benchmark_report.success_interval(2 / 3, 3) == stats.wilson_interval(2, 3)
    low, high = stats.wilson_interval(0, 2)
    assert low == 0.0 and 0.6 < high < 0.7  # not empty at 0 successes


def test_robustness_figure_is_a_readable_grid_with_wilson_bars():
    results = fake_results(6)
    env = results["environments"]["RaibertHopper-v0"]
    colors = benchmark_report.method_colors(results)
    counts = benchmark_report.episode_counts(env)
    assert counts == {"expert": 3, "PPO residual": 2, "PPO scratch": 2}
    fig = benchmark_report.robustness_figure("RaibertHopper-v0", env["robustness"], counts, colors)
    try:
        axes = [ax for ax in fig.axes if ax.get_visible()]
        assert len(axes) == 6
        assert {ax.get_subplotspec().get_gridspec().get_geometry() for ax in axes} == {(2, 3)}
        width, height = fig.get_size_inches() * 110  # the report's dpi
        assert width >= 1200 and height >= 600 and width / height < 2.5
        ax = axes[0]
        lines = {line.get_label().split(" (n=")[0]: line for line in ax.get_lines() if "(n=" in line.get_label()}
        assert {g: line.get_color() for g, line in lines.items()} == {g: colors[g] for g in lines}
        # the expert's point at the second level: 2 of 3 episodes, its error bar the Wilson interval
        bars = [c for c in ax.collections if isinstance(c, LineCollection)]
        spans = [tuple(seg[:, 1]) for c in bars for seg in c.get_segments()]
        assert any(np.allclose(span, stats.wilson_interval(2, 3)) for span in spans)
        assert "Wilson" in fig._suptitle.get_text()
    finally:
        benchmark_report.plt.close(fig)
    fig = benchmark_report.robustness_figure(
        "RaibertHopper-v0", dict(list(env["robustness"].items())[:2]), counts, colors
    )
    assert [ax.get_subplotspec().get_gridspec().get_geometry() for ax in fig.axes if ax.get_visible()] == [(1, 2)] * 2
    benchmark_report.plt.close(fig)


def test_every_plot_of_the_report_gets_the_same_colour_mapping(tmp_path, monkeypatch):
    seen = {}
    for name in ("bar_chart", "robustness_plot", "learning_plot"):
        monkeypatch.setattr(benchmark_report, name, lambda *a, _name=name: seen.setdefault(_name, a[-1]))
    monkeypatch.setattr(benchmark_report, "load_traces", lambda path: {})
    report = (benchmark_report.write(fake_results(), tmp_path)).read_text()
    assert set(seen) == {"bar_chart", "robustness_plot", "learning_plot"}
    colors = seen["bar_chart"]
    assert seen["robustness_plot"] is colors and seen["learning_plot"] is colors
    assert colors == {"expert": "k", "PPO residual": "C0", "PPO scratch": "C1"}
    assert "Error bars: 95% Wilson score intervals" in report


# ------------------------------------------------------------------ 4. videos
def test_hopper_video_is_640x480_with_the_time_command_and_speed_written_on(tmp_path):
    width, height = video_module.VIDEO_SIZE
    env = gym.make("RaibertHopper-v0", render_mode="rgb_array", width=width, height=height).unwrapped
    options = {"command": [0.8]}
    path = tmp_path / "hopper.mp4"
    video_module.record_video(env, baselines.make_expert(env), path, 0.2, seed=0, options=options)
    plain = video_module.VideoRecorder(env.unwrapped.dt, 0.2, text=False)
    run_episode(env, baselines.make_expert(env), seed=0, options=options, on_step=plain)
    env.close()
    frames = list(imageio.v3.imiter(path))
    assert len(frames) == len(plain.frames) >= 5
    assert frames[0].shape == plain.frames[0].shape == (480, 640, 3)
    written, bare = frames[-1].astype(float), plain.frames[-1].astype(float)

    def white(frame):  # pixels near white in every channel (the text; the sky is blue-grey)
        return int((frame[5:65, 5:250].min(axis=2) > 200).sum())

    assert white(written) > 50 and white(bare) == 0  # white text on the box
    assert np.abs(written[5:65, 5:250] - bare[5:65, 5:250]).mean() > 10
    assert np.abs(written[300:, :] - bare[300:, :]).mean() < 3  # the rest is the scene (mp4 is lossy)


def test_overlay_lines_name_time_command_and_measured_speed():
    info = {"command": np.array([0.8, -0.1]), "tracked_velocity": np.array([0.75, 0.0])}
    lines = video_module.overlay_lines(1.234, info, ("forward_speed", "lateral_speed"))
    assert lines == [
        "t =  1.23 s",
        "command (forward_speed, lateral_speed): +0.80, -0.10",
        "measured speed: +0.75, +0.00",
    ]
