#!/usr/bin/env python3
"""Benchmark the Python DESPOT against the C++ figures (RockSample(7,8), Tag).

Runs N seeded episodes (seeds spawned from one root seed) sequentially, so the
planning time per step is measured on an otherwise idle process.  Prints a
table and, as its last line, one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "hrc_planner"))   # the pure-Python solver, from the source tree

from hrc_planner.despot import DespotConfig, run_pomdp_episode

PROBLEMS = ('rocksample-7-8', 'rocksample-11-11', 'tag')
#: pruning constant of each C++ example
DEFAULT_PRUNING = {'rocksample-7-8': 0.0, 'rocksample-11-11': 0.0, 'tag': 0.01}


def make_model(name: str):
    if name.startswith('rocksample'):
        from hrc_planner.problems.rocksample import RockSample
        _, n, k = name.split('-')
        return RockSample(int(n), int(k))
    if name == 'tag':
        from hrc_planner.problems.tag import Tag
        return Tag()
    raise ValueError(f'unknown problem {name!r}; choose from {", ".join(PROBLEMS)}')


def _positive_float(text):
    v = float(text)
    if not v >= 0 or math.isinf(v):
        raise argparse.ArgumentTypeError(f'must be a finite number >= 0, got {text}')
    return v


def _positive_int(text):
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {text}')
    return v


def parse_args(argv=None):
    p = argparse.ArgumentParser(prog='scripts/bench_despot.py', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--problem', choices=PROBLEMS, default='rocksample-7-8')
    p.add_argument('--time-per-step', type=_positive_float, default=0.1,
                   help='wall-clock planning budget per step in seconds (default 0.1)')
    p.add_argument('--trials-per-step', type=_positive_int, default=None,
                   help='trial budget per step instead of (or as well as) time')
    p.add_argument('--runs', type=_positive_int, default=30, help='episodes (default 30)')
    p.add_argument('--seed', type=int, default=0, help='root seed of the episodes (default 0)')
    p.add_argument('--scenarios', type=_positive_int, default=500, help='K (default 500)')
    p.add_argument('--depth', type=_positive_int, default=90, help='search depth (default 90)')
    p.add_argument('--max-steps', type=_positive_int, default=90,
                   help='simulation length in steps (default 90)')
    p.add_argument('--pruning', type=_positive_float, default=None,
                   help='lambda (default: 0 for RockSample, 0.01 for Tag, as in the C++)')
    p.add_argument('--xi', type=float, default=0.95)
    p.add_argument('--particles', type=_positive_int, default=2000,
                   help='particles of the closed-loop belief (default 2000)')
    p.add_argument('--eager-rollouts', action='store_true',
                   help='roll out every child at expansion, as the C++ does (default: lazy)')
    p.add_argument('--json', metavar='PATH', default=None,
                   help='also write the summary and per-episode data to PATH')
    p.add_argument('--quiet', action='store_true', help='no per-episode lines')
    args = p.parse_args(argv)
    if args.time_per_step == 0 and args.trials_per_step is None:
        p.error('--time-per-step 0 needs --trials-per-step')
    return args


def _stderr(x):
    x = np.asarray(x, dtype=float)
    return float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else 0.0


def main(argv=None):
    args = parse_args(argv)
    model = make_model(args.problem)
    pruning = DEFAULT_PRUNING[args.problem] if args.pruning is None else args.pruning
    cfg = DespotConfig(num_scenarios=args.scenarios, search_depth=args.depth,
                       xi=args.xi, pruning=pruning, lazy_rollouts=not args.eager_rollouts)
    time_budget = args.time_per_step if args.time_per_step > 0 else None
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(args.seed).spawn(args.runs)]
    episodes = []
    t_start = time.perf_counter()
    for i, seed in enumerate(seeds):
        ep = run_pomdp_episode(model, cfg, seed, time_per_step=time_budget,
                         trials_per_step=args.trials_per_step, max_steps=args.max_steps,
                         num_particles=args.particles)
        episodes.append(ep)
        if not args.quiet:
            print(f'run {i + 1:3d}/{args.runs}  seed {seed:10d}  discounted {ep.discounted_return:8.3f}  '
                  f'undiscounted {ep.undiscounted_return:8.2f}  steps {ep.steps:3d}  '
                  f'trials/step {np.mean(ep.trials):7.1f}  plan max {max(ep.plan_times_s):.4f} s',
                  flush=True)
    disc = [e.discounted_return for e in episodes]
    undisc = [e.undiscounted_return for e in episodes]
    plan = np.concatenate([e.plan_times_s for e in episodes])
    trials = np.concatenate([e.trials for e in episodes])
    expanded = np.concatenate([e.expanded for e in episodes])
    summary = {
        'problem': args.problem,
        'time_per_step_s': args.time_per_step,
        'trials_budget': args.trials_per_step,
        'scenarios': args.scenarios,
        'depth': args.depth,
        'pruning': pruning,
        'lazy_rollouts': not args.eager_rollouts,
        'seed': args.seed,
        'runs': args.runs,
        'mean_discounted': float(np.mean(disc)),
        'stderr': _stderr(disc),
        'mean_undiscounted': float(np.mean(undisc)),
        'stderr_undiscounted': _stderr(undisc),
        'mean_steps': float(np.mean([e.steps for e in episodes])),
        'trials_per_step': float(trials.mean()),
        'expanded_per_step': float(expanded.mean()),
        'step_time_mean_s': float(plan.mean()),
        'step_time_median_s': float(np.median(plan)),
        'step_time_p99_s': float(np.percentile(plan, 99)),
        'step_time_max_s': float(plan.max()),
        'depletions': int(sum(e.depletions for e in episodes)),
        'wall_s': time.perf_counter() - t_start,
    }
    print()
    print(f'{"problem":16s} {"time/step":>9s} {"runs":>5s} {"discounted":>16s} {"undiscounted":>16s} '
          f'{"steps":>6s} {"trials/step":>11s} {"expanded/step":>13s} {"plan p99 s":>10s}')
    print(f'{args.problem:16s} {args.time_per_step:9.3g} {args.runs:5d} '
          f'{summary["mean_discounted"]:8.2f} +- {summary["stderr"]:4.2f} '
          f'{summary["mean_undiscounted"]:8.2f} +- {summary["stderr_undiscounted"]:4.2f} '
          f'{summary["mean_steps"]:6.1f} {summary["trials_per_step"]:11.1f} '
          f'{summary["expanded_per_step"]:13.1f} {summary["step_time_p99_s"]:10.4f}')
    if args.json:
        with open(args.json, 'w') as f:
            json.dump({'summary': summary,
                       'episodes': [{'discounted': e.discounted_return,
                                     'undiscounted': e.undiscounted_return,
                                     'steps': e.steps, 'trials': e.trials,
                                     'plan_times_s': e.plan_times_s} for e in episodes]}, f)
    print(json.dumps(summary))
    return 0


if __name__ == '__main__':
    sys.exit(main())
