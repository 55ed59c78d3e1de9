"""``chicken-traffic replay``: re-run the decision module over a ros-bridge recording and report agreement."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

EXIT_DISAGREES = 1


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "replay",
        help="re-run the decisions of a ros-bridge recording (.mcap) offline and compare",
        description="Feeds the recorded inputs to the decision module in the recorded order and clock and compares "
        "every decision with the recorded one. With the recorded seed they must be identical (exit code 1 if not); "
        "with --seed only the drawn actions may differ. Example: chicken-traffic replay run.mcap --out results/replay",
    )
    parser.add_argument("recording", type=Path, metavar="RUN.mcap", help="a file written by ros-bridge --record")
    parser.add_argument("--seed", type=int, help="draw with this seed instead of the recorded one")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--out", type=Path, metavar="DIR", help="also write decisions.csv and replay.{png,svg} here")
    parser.set_defaults(func=run)


def _summary(report) -> str:
    lines = [
        f"recording       {report.path}{'' if report.complete else '  (incomplete run)'}",
        *([f"lost            {report.lost}"] if report.lost else []),
        f"seed            {report.seed} (recorded {report.recorded_seed})",
        f"decisions       {report.decisions}",
        f"identical       {report.identical} ({report.agreement:.1%})",
        f"same action     {report.same_action}",
        f"same game       {report.same_game}  (every field but the drawn action)",
        f"commands        {report.identical_commands} of {report.commands} modulated cmd_vel identical",
    ]
    lines += [f"first mismatch  {json.dumps(report.mismatches[0])}"] if report.mismatches else []
    return "\n".join(lines)


def _write_outputs(report, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    table = out / "decisions.csv"
    with table.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(report.rows[0]) if report.rows else ["time_s"])
        writer.writeheader()
        writer.writerows(report.rows)
    from chicken_traffic.plotting import pyplot, save_figure

    plt = pyplot()
    figure, (probs, actions) = plt.subplots(2, 1, figsize=(7.0, 4.8), sharex=True)
    start = report.rows[0]["time_s"] if report.rows else 0.0
    times = [row["time_s"] - start for row in report.rows]
    nan = float("nan")
    for key, label, style in (("vehicle_yield_prob", "recorded", "o"), ("replayed_vehicle_yield_prob", "replayed", "x")):
        probs.plot(times, [nan if row[key] is None else row[key] for row in report.rows], style, label=label, markersize=4)
    probs.set_ylabel("P(vehicle yields)")
    probs.set_ylim(-0.02, 1.02)
    probs.legend(fontsize="small")
    probs.set_title(f"Replay of {Path(report.path).name}: {report.identical} of {report.decisions} decisions identical")
    for key, label, offset in (("recorded_action", "recorded", 0.03), ("replayed_action", "replayed", -0.03)):
        actions.step(times, [(row[key] == "SLOW") + offset for row in report.rows], where="post", label=label)
    actions.set_yticks([0, 1], ["FAST", "SLOW"])
    actions.set_xlabel("time since the first decision (s)")
    actions.legend(fontsize="small")
    for axes in (probs, actions):
        axes.grid(alpha=0.3)
    return [table, *save_figure(figure, out / "replay")]


def run(args: argparse.Namespace) -> int:
    from chicken_traffic.settings import checked_integer
    from vehicle_io.replay import replay

    if args.seed is not None:  # checked here: inside the replay a bad seed read as a bad recording
        checked_integer("--seed", args.seed, 0, None)
    report = replay(args.recording, seed=args.seed, progress=not args.json)
    print(json.dumps(report.to_dict(), indent=2) if args.json else _summary(report))
    if args.out is not None:
        for path in _write_outputs(report, args.out):
            print(path)
    same_seed = report.seed == report.recorded_seed
    return EXIT_DISAGREES if same_seed and (report.identical < report.decisions or report.identical_commands < report.commands) else 0
