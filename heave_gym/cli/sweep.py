"""``heave-gym sweep``: a training campaign (a grid of trainings) as Ray Tune trials."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from heave_gym.cli.options import UsageError, require, writable


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="a training campaign: a grid of trainings as Ray Tune trials",
        description="Run the trainings of a campaign file (algorithm × seed × sea state × "
        "hyperparameters, each a heave-gym train) as Ray Tune trials: CPUs per trial, a "
        "progress bar, checkpoints, resumption of an interrupted campaign (run the same "
        "command again), and a summary: held-out error per trial (summary.md, summary.json), "
        "learning curves with 95 %% bands across seeds (learning_curves.png) and the best "
        "trial's model (best/). Needs the rl and ray extras.",
    )  # fmt: skip
    p.add_argument("campaign", type=Path, help="the campaign file (YAML)")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default results/campaigns/<name>); resumed when it holds this "
        "campaign",
    )
    p.add_argument(
        "--address",
        default=None,
        help="the Ray cluster to join, e.g. HEAD:6379 (default $RAY_ADDRESS; neither: a Ray "
        "on this machine, started for the command)",
    )
    p.add_argument(
        "--storage",
        default=None,
        help="where Tune keeps trials and checkpoints (default <out>/tune; on several "
        "machines a folder all nodes see, or a URI such as s3://bucket/path)",
    )
    p.add_argument("--list", action="store_true", help="print the trials and stop")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from heave_gym.rl.campaign import CampaignError, load_campaign, trial_label

    try:
        campaign = load_campaign(args.campaign)
    except CampaignError as exc:
        raise UsageError(str(exc)) from None
    points = campaign.points()
    if args.list:
        for i, point in enumerate(points):
            print(f"{i:3d}  {trial_label(point) or '(the one trial)'}")
        print(f"{len(points)} trial(s) of {campaign.cpus:g} CPU(s) each")
        return 0
    require("rl", "stable_baselines3", "torch")
    require("ray", "ray", why=" (heave-gym sweep runs on Ray Tune)")
    from heave_gym.rl.campaign import run_campaign, summary_markdown

    out = args.out or Path("results/campaigns") / campaign.name
    writable(out)
    start = time.perf_counter()
    print(f"heave-gym sweep: {len(points)} trial(s) of campaign {campaign.name}, "
          f"{campaign.cpus:g} CPU(s) each", file=sys.stderr)  # fmt: skip
    try:
        summary = run_campaign(campaign, out, address=args.address, storage=args.storage,
                               progress=not args.no_progress)  # fmt: skip
    except CampaignError as exc:
        raise UsageError(str(exc)) from None
    print(summary_markdown(summary))
    done = sum(row["status"] == "done" for row in summary["trials"])
    print(f"wrote {out}/ (summary.json, summary.md, learning_curves.png, best/) in "
          f"{time.perf_counter() - start:.0f} s: {done} of {len(points)} trials done")  # fmt: skip
    return 0 if done == len(points) else 1
