#!/usr/bin/env bash
# Run the hrc stack once: set up, start every node on a fresh ROS domain, wait until the table
# is cleared (or a timeout), stop everything cleanly and print a summary.
#
# Usage: scripts/run_stack.sh [--scenario NAME|PATH] [--seed N] [--timeout S] [--out DIR]
#                             [--algorithm NAME] [--render[=gif|mp4]] [--no-record] [--skip-setup]
#                             [--help]
#   --scenario   hrc_prm scenario name (default, cans12, cans24, two_humans) or YAML path
#                (default: default)
#   --seed       episode seed (default: 0)
#   --timeout    seconds to wait for the task to finish (default: 120)
#   --out        output folder (default: runs/<UTC timestamp>/): summary.json, trace.jsonl,
#                logs/<node>.log, bag/ (the recorded run, rosbag2 MCAP), eval/ (its report.md,
#                metrics.json and plots), and with --render episode.gif (or .mp4) and frame.png
#   --algorithm  planner: despot (default), predict_then_act, greedy, oracle, or none (no
#                belief tracker and planner: the arm holds its home pose)
#   --render     render the episode offline (TinyRenderer) after the run
#   --no-record  do not record the run (no bag/, no eval/)
#   --skip-setup do not run scripts/setup.sh first (for repeated runs while developing)
# Nodes: record (first, stopped last), world, belief_tracker, planner, human. The world starts
# the episode clock, and the human its first reach, only when every other node has said ready
# on /hrc/ready (the planner once its model is warm and its inputs flow). Environment:
# HRC_DOMAIN_ID forces the ROS domain id (default: a free one in 1..100, locked while running).
# Exit status: 0 when the table was cleared, 1 when not (timeout or a node died), 2 on bad usage.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SCENARIO=default
SEED=0
TIMEOUT=120
OUT=""
RENDER=""
SKIP_SETUP=0
ALGORITHM=despot
RECORD=1

usage() { sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; }
die_usage() { printf 'run_stack.sh: %s (see --help)\n' "$*" >&2; exit 2; }
need_value() { [ $# -ge 2 ] && [ -n "$2" ] || die_usage "$1 needs a value"; }

while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) need_value "$@"; SCENARIO="$2"; shift 2 ;;
    --scenario=*) SCENARIO="${1#*=}"; shift ;;
    --seed) need_value "$@"; SEED="$2"; shift 2 ;;
    --seed=*) SEED="${1#*=}"; shift ;;
    --timeout) need_value "$@"; TIMEOUT="$2"; shift 2 ;;
    --timeout=*) TIMEOUT="${1#*=}"; shift ;;
    --out) need_value "$@"; OUT="$2"; shift 2 ;;
    --out=*) OUT="${1#*=}"; shift ;;
    --algorithm) need_value "$@"; ALGORITHM="$2"; shift 2 ;;
    --algorithm=*) ALGORITHM="${1#*=}"; shift ;;
    --render) RENDER=gif; shift ;;
    --render=gif|--render=mp4) RENDER="${1#*=}"; shift ;;
    --skip-setup) SKIP_SETUP=1; shift ;;
    --no-record) RECORD=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die_usage "unknown option '$1'" ;;
  esac
done
case "$ALGORITHM" in despot|predict_then_act|greedy|oracle|none) ;;
  *) die_usage "--algorithm must be despot, predict_then_act, greedy, oracle or none, got '$ALGORITHM'" ;; esac
[[ "$SEED" =~ ^[0-9]+$ ]] || die_usage "--seed must be a non-negative integer, got '$SEED'"
[[ "$TIMEOUT" =~ ^[0-9]+([.][0-9]+)?$ ]] || die_usage "--timeout must be a number of seconds, got '$TIMEOUT'"

say() { printf '[run_stack] %s\n' "$*"; }
STAMP="$(date -u +%Y%m%dT%H%M%SZ)"
OUT="${OUT:-$ROOT/runs/$STAMP}"
mkdir -p "$OUT/logs"
OUT="$(cd "$OUT" && pwd)"
LOGS="$OUT/logs"
T_START=$(date +%s.%N)

# --- set up and build ----------------------------------------------------------------------
if [ "$SKIP_SETUP" = 0 ]; then
  "$ROOT/scripts/setup.sh"
fi
set +u
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"
set -u
PY="${HRC_VENV:-$ROOT/.venv}/bin/python"
[ -x "$PY" ] || PY="$(command -v python3)"
LIB="$ROOT/install"
exe() { printf '%s/%s/lib/%s/%s' "$LIB" "$1" "$1" "$2"; }

# The planner needs the roadmap; without a planner (--algorithm none) a failure is a warning.
ROADMAP_REQUIRED=1
[ "$ALGORITHM" = none ] && ROADMAP_REQUIRED=0
if [ -x "$(exe hrc_prm build_roadmap)" ]; then
  say "roadmap cache for '$SCENARIO' (built only if missing or stale)"
  if "$(exe hrc_prm build_roadmap)" --scenario "$SCENARIO" > "$LOGS/build_roadmap.log" 2>&1; then
    tail -1 "$LOGS/build_roadmap.log"
  elif [ "$ROADMAP_REQUIRED" = 1 ]; then
    say "ERROR: build_roadmap failed, see $LOGS/build_roadmap.log"; tail -5 "$LOGS/build_roadmap.log" >&2
    exit 1
  else
    say "WARNING: build_roadmap failed (not needed by this stack yet), see $LOGS/build_roadmap.log"
  fi
fi

# --- a fresh ROS domain, localhost only -------------------------------------------------------
LOCK_DIR="${TMPDIR:-/tmp}/hrc-domains"
mkdir -p "$LOCK_DIR"
DOMAIN=""
if [ -n "${HRC_DOMAIN_ID:-}" ]; then
  DOMAIN="$HRC_DOMAIN_ID"
else
  for _ in $(seq 1 300); do
    cand=$(( (RANDOM % 100) + 1 ))
    exec {LOCK_FD}>"$LOCK_DIR/$cand.lock"
    if flock -n "$LOCK_FD"; then DOMAIN=$cand; break; fi
    exec {LOCK_FD}>&-
  done
  [ -n "$DOMAIN" ] || { say "ERROR: no free ROS domain id in 1..100"; exit 1; }
fi
export ROS_DOMAIN_ID="$DOMAIN"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export PYTHONUNBUFFERED=1 RCUTILS_COLORIZED_OUTPUT=0

# --- start the nodes, each in its own process group -----------------------------------------
NAMES=()
PIDS=()
start_node() {  # start_node NAME EXECUTABLE ARGS...
  local name="$1"; shift
  setsid "$@" > "$LOGS/$name.log" 2>&1 < /dev/null &
  NAMES+=("$name"); PIDS+=("$!")
  say "started $name (pid $!, log $LOGS/$name.log)"
}
alive() { kill -0 "$1" 2>/dev/null; }
stop_one() {  # SIGINT the group, wait up to 5 s, then SIGKILL; reap
  local name="$1" pid="$2" i
  if alive "$pid"; then
    kill -INT -- "-$pid" 2>/dev/null || true
    for i in $(seq 1 50); do alive "$pid" || break; sleep 0.1; done
    if alive "$pid"; then
      say "$name did not stop on SIGINT within 5 s: SIGKILL"
      kill -KILL -- "-$pid" 2>/dev/null || true
    fi
  fi
  kill -KILL -- "-$pid" 2>/dev/null || true   # anything left in its group
  local code=0
  wait "$pid" 2>/dev/null || code=$?
  printf '%s %s\n' "$name" "$code" >> "$OUT/exit_codes.txt"
}
STOPPED=0
REC_PID=""
STOP_ORDER=(planner belief_tracker human world)
stop_all() {  # consumers first (no input of a running node goes silent), one at a time (Fast DDS shutdown hang, see ENVIRONMENT.md)
  [ "$STOPPED" = 1 ] && return 0
  STOPPED=1
  local i name
  for name in "${STOP_ORDER[@]}"; do
    for i in "${!NAMES[@]}"; do
      [ "${NAMES[$i]}" = "$name" ] || continue
      stop_one "${NAMES[$i]}" "${PIDS[$i]}"
      sleep 0.2
    done
  done
  # the recorder last, so it has every node's final messages; SIGINT finishes the bag
  [ -n "$REC_PID" ] && stop_one record "$REC_PID"
  return 0
}
on_signal() { say "interrupted: stopping the nodes"; INTERRUPTED=1; }
INTERRUPTED=0
trap stop_all EXIT
trap on_signal INT TERM

WORLD_SUMMARY="$OUT/world_summary.json"
rm -f "$WORLD_SUMMARY" "$OUT/trace.jsonl" "$OUT/planner_summary.json" "$OUT/exit_codes.txt"
say "scenario '$SCENARIO', seed $SEED, ROS_DOMAIN_ID=$DOMAIN (localhost), timeout ${TIMEOUT} s, out $OUT"
BAG="$OUT/bag"
if [ "$RECORD" = 1 ]; then  # first, so it sees every node's first messages; stopped last
  rm -rf "$BAG" "$OUT/eval"
  setsid "$(exe hrc_bag record)" --ros-args -p "output:=$BAG" > "$LOGS/record.log" 2>&1 < /dev/null &
  REC_PID=$!
  say "started record (pid $REC_PID, log $LOGS/record.log, bag $BAG)"
  for _ in $(seq 1 100); do grep -q "recording to" "$LOGS/record.log" 2>/dev/null && break; sleep 0.1; done
  grep -q "recording to" "$LOGS/record.log" 2>/dev/null || say "WARNING: the recorder is not up yet (see $LOGS/record.log)"
fi
READY_NODES=human
[ "$ALGORITHM" != none ] && READY_NODES=human,belief_tracker,planner
start_node world "$(exe hrc_sim world)" --ros-args -p "scenario:=$SCENARIO" \
  -p "summary_path:=$WORLD_SUMMARY" -p "trace_path:=$OUT/trace.jsonl" -p "wait_for_ready:=$READY_NODES"
# The human holds still until every node that listens to the hand (world, belief tracker,
# planner, recorder) has subscribed: the first reach is then planned for and recorded.
HAND_SUBSCRIBERS=$(( 1 + RECORD ))
BELIEF_SUBSCRIBERS=0   # the planner and the recorder on the belief tracker's topics
if [ "$ALGORITHM" != none ]; then
  BELIEF_SUBSCRIBERS=$(( 1 + RECORD ))
  HAND_SUBSCRIBERS=$(( HAND_SUBSCRIBERS + 2 ))
  start_node belief_tracker "$(exe hrc_belief belief_tracker)" --ros-args -p "human_ids:=['*']"
  start_node planner "$(exe hrc_planner planner)" --ros-args -p "scenario:=$SCENARIO" \
    -p "algorithm:=$ALGORITHM" -p "seed:=$SEED" -p "summary_path:=$OUT/planner_summary.json"
fi
start_node human "$(exe hrc_sim human)" --ros-args -p "scenario:=$SCENARIO" -p "seed:=$SEED" \
  -p "wait_for_subscribers:=$HAND_SUBSCRIBERS" -p "wait_for_goal_subscribers:=$RECORD" \
  -p "wait_for_belief_subscribers:=$BELIEF_SUBSCRIBERS" -p "wait_for_start:=true"

# --- wait until done, a node dies, or the timeout ---------------------------------------------
STATUS=timeout
deadline=$(awk -v t="$(date +%s.%N)" -v d="$TIMEOUT" 'BEGIN { printf "%.3f", t + d }')
while :; do
  if [ -f "$WORLD_SUMMARY" ] && grep -q '"done": true' "$WORLD_SUMMARY"; then STATUS=done; break; fi
  dead=""
  for i in "${!PIDS[@]}"; do alive "${PIDS[$i]}" || dead="${NAMES[$i]}"; done
  if [ -n "$dead" ]; then STATUS="died:$dead"; say "ERROR: $dead exited early (see $LOGS/$dead.log)"; break; fi
  [ "$INTERRUPTED" = 1 ] && { STATUS=interrupted; break; }
  if awk -v t="$(date +%s.%N)" -v d="$deadline" 'BEGIN { exit !(t >= d) }'; then break; fi
  sleep 0.2
done
say "stopping ($STATUS)"
stop_all
trap - INT TERM

# --- pictures and summary -----------------------------------------------------------------------
RENDERED=""
if [ -n "$RENDER" ] && [ -s "$OUT/trace.jsonl" ]; then
  say "rendering the episode (TinyRenderer) to $OUT/episode.$RENDER"
  if "$(exe hrc_sim render_episode)" --trace "$OUT/trace.jsonl" --scenario "$SCENARIO" \
      --out "$OUT/episode.$RENDER" --frame "$OUT/frame.png" > "$LOGS/render.log" 2>&1; then
    RENDERED="$OUT/episode.$RENDER"
  else
    say "WARNING: rendering failed, see $LOGS/render.log"
  fi
fi

T_END=$(date +%s.%N)
"$PY" - "$OUT" "$STATUS" "$SCENARIO" "$SEED" "$TIMEOUT" "$DOMAIN" "$T_START" "$T_END" \
    "$RENDERED" "$ALGORITHM" "${NAMES[*]}" <<'PYEOF'
import json, math, re, sys
from pathlib import Path

out, status, scenario, seed, timeout, domain, t0, t1, rendered, algorithm, names = sys.argv[1:12]
out = Path(out)

def load(name):
    try:
        return json.loads((out / name).read_text())
    except (OSError, ValueError):
        return {}

world = load("world_summary.json")
planner = load("planner_summary.json")
events = world.get("safety_events") or {}
exit_codes = {}
try:
    for line in (out / "exit_codes.txt").read_text().splitlines():
        name, code = line.split()
        exit_codes[name] = int(code)
except (OSError, ValueError):
    pass
# Error lines in the node logs (rclpy's [ERROR], a traceback, a node's "error:" line).
ERROR = re.compile(r"\[ERROR\]|^Traceback|\] error|^\[[a-z_]+\] error:")
log_errors = {}
for log in sorted((out / "logs").glob("*.log")):
    if log.stem in ("build_roadmap", "evaluate", "render"):
        continue
    n = sum(1 for line in log.read_text(errors="replace").splitlines() if ERROR.search(line))
    if n:
        log_errors[log.stem] = n
summary = {
    "done": bool(world.get("done", False)),
    "completion_time_s": world.get("completion_time_s"),
    "cans_by_agent": world.get("cans_by_agent", {}),
    "min_separation_m": world.get("min_separation_m"),
    "safety_events": {k: events.get(k, 0) for k in (
        "contacts", "separation_violations", "rejected_inputs", "speed_reductions",
        "protective_stops", "retreats", "watchdog", "total")},
    "ready_wait_s": world.get("ready_wait_s"),
    "planner": {k: planner.get(k) for k in (
        "decisions", "brakes", "stale_brakes", "watchdog_brakes", "watchdog_firings",
        "voided_decisions", "overruns", "rejected_total", "decision_time_p50_s",
        "decision_time_p99_s", "decision_latency_p99_s", "warm_up_s")} if planner else None,
    "exit_codes": exit_codes,
    "log_errors": log_errors,
    "status": status,
    "scenario": world.get("scenario", scenario),
    "seed": int(seed),
    "timeout_s": float(timeout),
    "wall_time_s": round(float(t1) - float(t0), 2),
    "sim_elapsed_s": world.get("elapsed_s"),
    "total_cans": world.get("total"),
    "remaining": world.get("remaining"),
    "taken": world.get("taken", []),
    "ros_domain_id": int(domain),
    "algorithm": algorithm,
    "nodes": names.split(),
    "logs": str(out / "logs"),
    "trace": str(out / "trace.jsonl"),
    "render": rendered or None,
}
(out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

def fmt(v, unit=""):
    return "n/a" if v is None else (f"{v:.3f}{unit}" if isinstance(v, float) else f"{v}{unit}")

ev = summary["safety_events"]
lines = [
    "=" * 64,
    f" hrc run: scenario {summary['scenario']!r}, seed {summary['seed']}, planner {algorithm}  ->  {status.upper()}",
    "=" * 64,
    f" table cleared     : {'yes' if summary['done'] else 'no'}"
    + (f" ({len(summary['remaining'] or [])} cans left)" if not summary['done'] else ""),
    f" completion time   : {fmt(summary['completion_time_s'], ' s')} (simulated)",
    f" cans by agent     : " + ", ".join(f"{k} {v}" for k, v in summary["cans_by_agent"].items()),
    f" min hand-arm dist : {fmt(summary['min_separation_m'], ' m')}",
    f" safety events     : {ev['contacts']} contacts, {ev['separation_violations']} separation "
    f"violations, {ev['rejected_inputs']} rejected inputs",
    f" graph ready after : {fmt(summary['ready_wait_s'], ' s')} (the episode clock starts then)",
]
if planner:
    lines.append(f" planner           : {planner.get('decisions', 0)} decisions, p50 "
                 f"{1e3 * (planner.get('decision_time_p50_s') or 0):.1f} ms, p99 "
                 f"{1e3 * (planner.get('decision_time_p99_s') or 0):.1f} ms, "
                 f"{planner.get('watchdog_firings', 0)} watchdog firings")
lines += [
    f" node exits        : " + (", ".join(f"{k} {v}" for k, v in exit_codes.items()) or "n/a")
    + ("" if not log_errors else f"; ERROR lines in logs: {log_errors}"),
    f" wall time         : {summary['wall_time_s']:.1f} s (ROS_DOMAIN_ID {domain})",
    f" output            : {out}/summary.json" + (f", {rendered}" if rendered else ""),
    "=" * 64,
]
print("\n".join(lines))
PYEOF

# --- the recorded run, evaluated from the bag alone ---------------------------------------------
if [ "$RECORD" = 1 ]; then
  if [ -d "$BAG" ] && "$(exe hrc_eval evaluate)" "$BAG" --out "$OUT/eval" --scenario "$SCENARIO" > "$LOGS/evaluate.log" 2>&1; then
    sed -n '1,20p' "$LOGS/evaluate.log" | grep -v '^report:\|^metrics:'
  else
    say "WARNING: evaluating the bag failed, see $LOGS/evaluate.log"; tail -5 "$LOGS/evaluate.log" >&2 || true
  fi
  say "bag:    $BAG"
  say "report: $OUT/eval/report.md"
fi
[ "$STATUS" = done ]
