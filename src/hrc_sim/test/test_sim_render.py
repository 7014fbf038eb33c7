"""Pictures: a trace renders to GIF, MP4 and PNG offline, and trace files round-trip."""
import json

import imageio.v2 as imageio
import numpy as np

from hrc_prm.scenario import load_scenario
from hrc_sim.world_episode import run_world_episode
from hrc_sim.render import main, read_trace, render_states, write_video
from hrc_sim.world import World


def test_trace_renders_to_gif_and_mp4(tmp_path):
    s = load_scenario("default")
    ep = run_world_episode(s, seed=0, max_time=1.0, trace_rate_hz=10)
    assert 10 <= len(ep.trace) <= 13
    trace = tmp_path / "trace.jsonl"
    trace.write_text(json.dumps({"scenario": "default"}) + "\n"
                     + "".join(json.dumps(t) + "\n" for t in ep.trace) + '{"t": 1.')  # cut line
    header, states = read_trace(trace)
    assert header["scenario"] == "default" and states == ep.trace
    with World(s) as w:
        frames = list(render_states(w, states, 64, 48))
    assert len(frames) == len(states)
    assert not np.array_equal(frames[0], frames[-1]), "the hand moved between the frames"
    for suffix in ("gif", "mp4"):
        out = tmp_path / f"ep.{suffix}"
        assert write_video(iter(frames), out, fps=10) == len(frames)
        assert out.stat().st_size > 1000
    assert len(imageio.mimread(tmp_path / "ep.gif")) == len(frames)


def test_cli_writes_a_frame_from_a_trace(tmp_path):
    s = load_scenario("default")
    ep = run_world_episode(s, seed=1, max_time=0.5, trace_rate_hz=10)
    trace = tmp_path / "trace.jsonl"
    trace.write_text("".join(json.dumps(t) + "\n" for t in ep.trace))
    png = tmp_path / "f.png"
    assert main(["--trace", str(trace), "--frame", str(png), "--width", "80",
                 "--height", "60"]) == 0
    assert imageio.imread(png).shape == (60, 80, 3)
