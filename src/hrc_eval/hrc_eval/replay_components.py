"""`replay_components BAG --out DIR`: re-run the belief tracker (and the planner, planning
without commanding) on a recorded run's inputs and compare their outputs with the recorded ones.

On a fresh ROS domain it starts a recorder (of `/replay/**`), a belief tracker whose beliefs
are remapped to `/replay/<h>/goal_belief`, and a planner with `command:=false` whose
trajectory and status go to `/replay/arm_controller/joint_trajectory` and
`/replay/planner/status` (so nothing commands an arm); all on the bag's time (`use_sim_time`,
the player's `/clock`). Then it plays the bag's `/scene`, `/<h>/hand` and `/joint_states` (and
the recorded `/<h>/goal_belief` when the planner is to see the recorded beliefs), stops the
nodes (the recorder last) and writes DIR/replay_bag/, DIR/comparison.json and
DIR/comparison.md: beliefs matched by stamp (argmax agreement, largest probability
difference, accuracy against /<h>/true_goal), planner decisions matched by time (same action
and target, brakes, planning times). This is how a new belief or planner version is checked
against old data. Extra node parameters: --belief-param NAME:=VALUE, --planner-param NAME:=VALUE.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def exe(package: str, name: str) -> str:
    from ament_index_python.packages import get_package_prefix
    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"{path} missing: is {package} built?")
    return str(path)


class Proc:
    def __init__(self, name: str, argv: list[str], env: dict, log_dir: Path):
        self.name = name
        self.log = log_dir / f"{name}.log"
        self._f = open(self.log, "wb")
        self.p = subprocess.Popen(argv, env=env, stdout=self._f, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, start_new_session=True)

    def stop(self, timeout: float = 5.0) -> int | None:
        if self.p.poll() is None:
            os.killpg(self.p.pid, signal.SIGINT)
            try:
                self.p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.p.pid, signal.SIGKILL)
                self.p.wait(timeout=5)
        try:
            os.killpg(self.p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self._f.close()
        return self.p.returncode


def wait_until(cond, timeout: float, period: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(period)
    return bool(cond())


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="replay_components", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--no-belief", action="store_true", help="do not re-run the belief tracker")
    ap.add_argument("--no-planner", action="store_true", help="do not re-run the planner")
    ap.add_argument("--planner-belief", choices=("replayed", "recorded"), default=None,
                    help="beliefs the planner sees (default: replayed if the belief tracker runs)")
    ap.add_argument("--rate", type=float, default=1.0, help="playback rate (1: real time)")
    ap.add_argument("--belief-param", action="append", default=[], metavar="NAME:=VALUE")
    ap.add_argument("--planner-param", action="append", default=[], metavar="NAME:=VALUE")
    ap.add_argument("--domain", type=int, default=None,
                    help="ROS domain id (default: $ROS_DOMAIN_ID, else 105)")
    ap.add_argument("--ready-timeout", type=float, default=60.0,
                    help="s to wait for the nodes (the planner loads its roadmap)")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from hrc_bag.bag import BagReader
    from hrc_eval.bag_compare import compare_bags, comparison_markdown

    bag = Path(args.bag)
    if not bag.exists():
        print(f"replay_components: bag {bag} does not exist", file=sys.stderr)
        return 2
    if args.no_belief and args.no_planner:
        print("replay_components: nothing to replay (--no-belief and --no-planner)", file=sys.stderr)
        return 2
    reader = BagReader(bag)
    scene = reader.decoded(["/scene"]).get("/scene", [])
    humans = list(scene[-1][1].human_ids) if scene else []
    needed = ["/scene"] + [f"/{h}/hand" for h in humans] + ([] if args.no_planner else ["/joint_states"])
    missing = [t for t in needed if t not in reader.topics] + ([] if humans else ["/scene (human ids)"])
    if missing:
        print(f"replay_components: {bag} lacks {', '.join(missing)}", file=sys.stderr)
        return 1
    scenario = scene[0][1].scenario
    status = reader.decoded(["/planner/status"]).get("/planner/status", [])
    algorithm = status[0][1].algorithm if status else "despot"
    planner_belief = args.planner_belief or ("recorded" if args.no_belief else "replayed")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    replay_bag = out / "replay_bag"
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain if args.domain is not None
                                               else os.environ.get("ROS_DOMAIN_ID", "105")),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    procs: list[Proc] = []
    expect = []
    try:
        procs.append(Proc("record", [exe("hrc_bag", "record"), "--ros-args", "-p", f"output:={replay_bag}",
                                     "-p", "regex:=^/replay/", "-p", "overwrite:=true",
                                     "-p", "flush_period_s:=0.5", "-p", "discovery_period_s:=0.2"], env, logs))
        sim = ["-p", "use_sim_time:=true"]
        if not args.no_belief:
            ids = "[" + ",".join(f"'{h}'" for h in humans) + "]"
            argv = [exe("hrc_belief", "belief_tracker"), "--ros-args", *sim, "-p", f"human_ids:={ids}",
                    "-p", "marker_topic:=/replay/markers", "-r", "/diagnostics:=/replay/diagnostics"]
            for h in humans:
                argv += ["-r", f"/{h}/goal_belief:=/replay/{h}/goal_belief"]
                expect.append(f"/replay/{h}/goal_belief")
            for p in args.belief_param:
                argv += ["-p", p]
            procs.append(Proc("belief_tracker", argv, env, logs))
        if not args.no_planner:
            argv = [exe("hrc_planner", "planner"), "--ros-args", *sim, "-p", "command:=false",
                    "-p", f"scenario:={scenario}", "-p", f"algorithm:={algorithm}",
                    "-r", "/arm_controller/joint_trajectory:=/replay/arm_controller/joint_trajectory",
                    "-r", "/planner/status:=/replay/planner/status", "-r", "/diagnostics:=/replay/diagnostics"]
            if planner_belief == "replayed" and not args.no_belief:
                for h in humans:
                    argv += ["-r", f"/{h}/goal_belief:=/replay/{h}/goal_belief"]
            for p in args.planner_param:
                argv += ["-p", p]
            procs.append(Proc("planner", argv, env, logs))
            expect.append("/replay/planner/status")
        meta = replay_bag / "metadata.yaml"
        ok = wait_until(lambda: meta.exists() and all(t in meta.read_text() for t in expect),
                        args.ready_timeout)
        if not ok:
            print(f"replay_components: the recorder did not see {expect} within "
                  f"{args.ready_timeout:g} s (logs in {logs})", file=sys.stderr)
            return 1
        play_topics = list(needed)
        if not args.no_planner and planner_belief == "recorded":
            play_topics += [f"/{h}/goal_belief" for h in humans if f"/{h}/goal_belief" in reader.topics]
        player = Proc("play", [exe("hrc_bag", "play"), str(bag), "--ros-args",
                               "-p", f"topics:={','.join(play_topics)}", "-p", "clock_hz:=100.0",
                               "-p", f"rate:={args.rate}", "-p", "wait_for_subscribers:=1",
                               "-p", "wait_timeout_s:=20.0"], env, logs)
        duration = ((reader.end_ns or 0) - (reader.start_ns or 0)) * 1e-9 / max(args.rate, 1e-3)
        try:
            player.p.wait(timeout=duration + 60)
        except subprocess.TimeoutExpired:
            pass
        player.stop()
        if player.p.returncode != 0:
            print(f"replay_components: play failed (see {player.log})", file=sys.stderr)
            return 1
        time.sleep(0.5)     # the last outputs reach the recorder
    finally:
        for p in reversed(procs):     # the recorder (first) stops last
            p.stop()
    comp = compare_bags(str(bag), str(replay_bag), humans)
    comp.update({"humans": humans, "scenario": scenario, "algorithm": algorithm,
                 "planner_belief": None if args.no_planner else planner_belief})
    (out / "comparison.json").write_text(json.dumps(comp, indent=1))
    md = comparison_markdown(comp)
    (out / "comparison.md").write_text(md)
    print(md)
    print(f"wrote {out / 'comparison.json'}, {out / 'comparison.md'}, bag {replay_bag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
