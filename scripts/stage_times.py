"""Where a `dvc repro` spends its time: each stage forced and timed on its own, as a table.

    python scripts/stage_times.py                      # every stage of dvc.yaml, in file order
    python scripts/stage_times.py --only 'cartpole' --skip 'gail,gaifo,fem,report'
    python scripts/stage_times.py --json times.json    # also the figures, for a later comparison
    python scripts/stage_times.py --log repro.log      # times of a run that already happened

`--log` reads the output of a real `dvc repro` whose every line starts with the epoch seconds
it was printed at (`dvc repro 2>&1 | python scripts/stage_times.py --stamp > repro.log`): a
stage's time is from its "Running stage" line to the next one (or the log's last line).

Stages run one at a time, in dvc.yaml's order (which is a topological order here), each with
`dvc repro --force --single-item`, so a stage's time is its own command's, plus DVC's per-call
overhead (measured once at the end: `dvc repro` of a stage with nothing to do). Run it
in a work tree whose upstream outputs exist, or on a fresh clone from the first stage on.
Written by hand because DVC records no stage durations.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _stages() -> list[str]:
    listed = subprocess.run(
        ["dvc", "stage", "list", "--names-only"], cwd=REPO, check=True, capture_output=True,
        text=True,
    ).stdout.split()  # fmt: skip
    return listed


def _timed(args: list[str]) -> tuple[float, int]:
    start = time.perf_counter()
    done = subprocess.run(args, cwd=REPO, capture_output=True, text=True)
    if done.returncode:
        sys.stderr.write(done.stdout[-2000:] + done.stderr[-2000:])
    return time.perf_counter() - start, done.returncode


def table(rows: list[dict[str, float | str]]) -> str:
    """A markdown table of stage times with each stage's share of the total."""
    total = sum(float(r["seconds"]) for r in rows) or 1.0
    out = ["| stage | seconds | share |", "|---|---|---|"]
    out += [f"| {r['stage']} | {float(r['seconds']):.1f} | {float(r['seconds']) / total:.1%} |"
            for r in rows]  # fmt: skip
    out.append(f"| **total** | **{total:.1f}** | |")
    return "\n".join(out)


def stamp() -> None:
    """Copy stdin to stdout, each line prefixed with the epoch seconds it arrived at."""
    for line in sys.stdin:
        sys.stdout.write(f"{time.time():.2f} {line}")
        sys.stdout.flush()


def from_log(path: Path) -> list[dict[str, float | str]]:
    """Stage times from a stamped `dvc repro` log (see --log)."""
    starts: list[tuple[str, float]] = []
    last = 0.0
    for line in path.read_text().splitlines():
        when, _, text = line.partition(" ")
        try:
            last = float(when)
        except ValueError:
            continue
        match = re.search(r"Running stage '([^']+)'", text)
        if match:
            starts.append((match.group(1), last))
    ends = [t for _, t in starts[1:]] + [last]
    return [{"stage": name, "seconds": round(end - t, 1)}
            for (name, t), end in zip(starts, ends, strict=True)]  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", default="", help="comma-separated substrings a stage must hold")
    parser.add_argument("--skip", default="", help="comma-separated substrings to leave out")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    parser.add_argument("--log", type=Path, help="read the times off a stamped dvc repro log")
    parser.add_argument("--stamp", action="store_true", help="stamp stdin's lines (for --log)")
    args = parser.parse_args()
    if args.stamp:
        return stamp()
    if args.log:
        rows = from_log(args.log)
        print(table(rows))
        if args.json:
            args.json.write_text(json.dumps({"stages": rows}, indent=2))
        return
    only = [s for s in args.only.split(",") if s]
    skip = [s for s in args.skip.split(",") if s]
    stages = [
        s for s in _stages()
        if (not only or any(o in s for o in only)) and not any(k in s for k in skip)
    ]  # fmt: skip
    rows: list[dict[str, float | str]] = []
    for stage in stages:
        seconds, code = _timed(["dvc", "repro", "--force", "--single-item", stage])
        rows.append({"stage": stage, "seconds": round(seconds, 1)})
        print(f"{stage:<45} {seconds:8.1f} s{'  FAILED' if code else ''}", flush=True)
        if code:
            sys.exit(f"error: {stage} failed; the times above are complete")
    overhead, _ = _timed(["dvc", "repro", "--single-item", stages[0]])
    print(table(rows))
    print(f"\nDVC's own time per call (a stage with nothing to do): {overhead:.1f} s, "
          f"included in every row above")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps({"stages": rows, "dvc_per_call": overhead}, indent=2))


if __name__ == "__main__":
    main()
