"""Pictures of an episode: replay a trace in a World and render it with TinyRenderer.

Offline and deterministic: no GPU, no display, no DDS. The trace is the JSON-lines file the
world node writes (`trace_path`, first line a header naming the scenario) or the one a
headless episode records; `render_episode` turns it into a GIF or an MP4 (imageio) and can
save a single frame as PNG.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np


def read_trace(path: str | Path) -> tuple[dict, list[dict]]:
    """(header, states) of a JSON-lines trace; the header is {} when the file has none."""
    header: dict = {}
    states: list[dict] = []
    with open(path) as f:
        for n, line in enumerate(f):
            line = line.strip()
            if not line:
                continue
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                break  # a line cut by a kill: keep what came before
            if "t" in d:
                states.append(d)
            elif n == 0:
                header = d
    return header, states


def render_states(world, states: Sequence[dict], width: int, height: int,
                  camera: dict | None = None) -> Iterable[np.ndarray]:
    """One RGB frame per state, posing `world` (no stepping) at each."""
    for s in states:
        world.set_state(s["q"], s.get("hands", {}), s.get("remaining"))
        yield world.render(width, height, camera)


def write_video(frames: Iterable[np.ndarray], out: str | Path, fps: float) -> int:
    """GIF or MP4 by the file suffix; returns the number of frames written."""
    import imageio.v2 as imageio

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    if out.suffix.lower() == ".gif":
        writer = imageio.get_writer(out, mode="I", duration=1.0 / fps, loop=0)
    elif out.suffix.lower() in (".mp4", ".m4v", ".mov"):
        writer = imageio.get_writer(out, fps=fps, codec="libx264", quality=6,
                                    macro_block_size=2)  # even sizes suffice for yuv420p
    else:
        raise ValueError(f"{out}: use a .gif or .mp4 file name")
    with writer:
        for frame in frames:
            writer.append_data(frame)
            n += 1
    return n


def _subsample(states: list[dict], fps: float) -> list[dict]:
    out, next_t = [], -1e9
    for s in states:
        if s["t"] + 1e-9 >= next_t:
            out.append(s)
            next_t = s["t"] + 1.0 / fps
    if states and out[-1] is not states[-1]:
        out.append(states[-1])
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="render_episode",
        description="Render an hrc episode to GIF/MP4 (pybullet TinyRenderer + imageio), from "
                    "a world trace (trace.jsonl) or from a headless episode run here (no DDS).")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--trace", help="JSON-lines trace written by the world node (trace_path)")
    src.add_argument("--headless", action="store_true",
                     help="run world + human in this process (the arm idle) and render that")
    ap.add_argument("--scenario", default=None,
                    help="scenario name or path (default: the trace header's, else 'default')")
    ap.add_argument("--seed", type=int, default=0, help="episode seed for --headless")
    ap.add_argument("--out", default=None, help="output .gif or .mp4 (omit to write only --frame)")
    ap.add_argument("--fps", type=float, default=10.0, help="frames per simulated second")
    ap.add_argument("--width", type=int, default=400)
    ap.add_argument("--height", type=int, default=300)
    ap.add_argument("--frame", default=None, help="also save one frame as PNG here")
    ap.add_argument("--frame-time", type=float, default=None,
                    help="simulated time of --frame, s (default: the middle of the episode)")
    args = ap.parse_args(argv)
    if args.out is None and args.frame is None:
        ap.error("nothing to write: give --out and/or --frame")

    from hrc_prm.scenario import load_scenario
    from hrc_sim.world import World

    if args.trace:
        header, states = read_trace(args.trace)
        scenario = load_scenario(args.scenario or header.get("scenario_source")
                                 or header.get("scenario") or "default")
    else:
        from hrc_sim.world_episode import run_world_episode
        scenario = load_scenario(args.scenario or "default")
        states = run_world_episode(scenario, seed=args.seed, trace_rate_hz=max(args.fps, 1.0)).trace
    if not states:
        print(f"render_episode: no states in {args.trace}", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    with World(scenario) as world:
        if args.frame:
            t = args.frame_time if args.frame_time is not None else states[-1]["t"] / 2
            state = min(states, key=lambda s: abs(s["t"] - t))
            import imageio.v2 as imageio
            img = next(iter(render_states(world, [state], args.width, args.height)))
            Path(args.frame).parent.mkdir(parents=True, exist_ok=True)
            imageio.imwrite(args.frame, img)
            print(f"render_episode: frame at t = {state['t']:.2f} s -> {args.frame}")
    n = 0
    if args.out:
        with World(scenario) as world:
            frames = render_states(world, _subsample(states, args.fps), args.width, args.height)
            n = write_video(frames, args.out, args.fps)
        print(f"render_episode: {n} frames ({args.width}x{args.height}, {args.fps:g} fps, "
              f"{states[-1]['t']:.1f} s simulated) -> {args.out} in "
              f"{time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
