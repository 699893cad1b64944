"""Where a `dvc repro` spends its time: each stage forced and timed on its own, as a table.

    python scripts/stage_times.py                      # every stage of dvc.yaml, in file order
    python scripts/stage_times.py --only 'cartpole' --skip 'gail,gaifo,fem,report'
    python scripts/stage_times.py --json times.json    # also the figures, for a later comparison
    python scripts/stage_times.py --log repro.log      # times of a run that already happened
    python scripts/stage_times.py --run 'dvc repro'    # run it, time each stage and its CPU
    python scripts/stage_times.py --compare before.json after.json   # two such runs, side by side

`--run` runs the command in this checkout (a fresh clone: the whole pipeline) and reports each
stage's wall time, its CPU utilization where the command is dvc itself (stages one after
another), and the whole run's wall time and average CPU utilization over all its processes.
Where the command runs several `dvc repro` side by side (`make repro`), their lines interleave,
so a stage runs from its "Running stage" line to the last write of its outputs (dvc.lock's
`outs`), and each row says when, in seconds from the start, it began and ended.

`--compare` sets two `--json` files side by side: each stage's seconds before and after and their
ratio, the stages summed per domain (the part of the name after `@`), and the whole runs.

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
import os
import re
import resource
import shlex
import subprocess
import sys
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def _stages() -> list[str]:
    listed = subprocess.run(
        ["dvc", "stage", "list", "--names-only"], cwd=REPO, check=True, capture_output=True,
        text=True,
    ).stdout.split()  # fmt: skip
    return listed


def _timed(args: list[str]) -> tuple[float, float, int]:
    """Wall seconds, CPU seconds (user + system, of the command and its children) and exit
    status of a command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(args, cwd=REPO, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode:
        sys.stderr.write(done.stdout[-2000:] + done.stderr[-2000:])
    return wall, cpu, done.returncode


def table(rows: list[dict[str, float | str]]) -> str:
    """A markdown table of stage times with each stage's share of the total and, where it was
    measured, its CPU utilization (CPU seconds over wall seconds: 100% is one core busy), or
    when it began and ended (seconds from the start) where stages overlapped."""
    total = sum(float(r["seconds"]) for r in rows) or 1.0
    spans = all("from" in r for r in rows)
    head, rule = "| stage | seconds | share | CPU |", "|---|---|---|---|"
    out = [head + (" from | to |" if spans else ""), rule + ("---|---|" if spans else "")]
    for r in rows:
        seconds = float(r["seconds"])
        cpu = f"{float(r['cpu_seconds']) / seconds:.0%}" if "cpu_seconds" in r and seconds else "-"
        span = f" {float(r['from']):.0f} | {float(r['to']):.0f} |" if spans else ""
        out.append(f"| {r['stage']} | {seconds:.1f} | {seconds / total:.1%} | {cpu} |{span}")
    cpu_total = sum(float(r.get("cpu_seconds", 0)) for r in rows)
    shown = f"{cpu_total / total:.0%}" if all("cpu_seconds" in r for r in rows) else "-"
    out.append(f"| **total** | **{total:.1f}** | | {shown} |" + (" | |" if spans else ""))
    return "\n".join(out)


def compare(before: dict, after: dict) -> str:
    """Markdown tables of two timed runs (`--json` files): per domain, per stage, the whole run."""

    def seconds(run: dict) -> dict[str, float]:
        return {str(r["stage"]): float(r["seconds"]) for r in run["stages"]}

    old, new = seconds(before), seconds(after)
    names = [*old, *(n for n in new if n not in old)]
    domains: dict[str, list[float]] = {}
    for name in names:
        sums = domains.setdefault(name.partition("@")[2] or "(shared)", [0.0, 0.0])
        sums[0] += old.get(name, 0.0)
        sums[1] += new.get(name, 0.0)

    def ratio(a: float, b: float) -> str:
        return f"{b / a:.2f}" if a else "-"

    out = ["| domain | before (s) | after (s) | after / before |", "|---|---|---|---|"]
    out += [f"| {d} | {a:.1f} | {b:.1f} | {ratio(a, b)} |" for d, (a, b) in domains.items()]
    a, b = sum(old.values()), sum(new.values())
    out += [f"| **stage work** | **{a:.1f}** | **{b:.1f}** | **{ratio(a, b)}** |", ""]
    out += ["| stage | before (s) | after (s) | after / before |", "|---|---|---|---|"]
    for name in names:
        a, b = old.get(name, 0.0), new.get(name, 0.0)
        out.append(f"| {name} | {a:.1f} | {b:.1f} | {ratio(a, b)} |")
    if "run" in before and "run" in after:
        x, y = before["run"], after["run"]
        out += ["", "| whole run | before | after | after / before |", "|---|---|---|---|"]
        for key, unit in (("wall_seconds", "s"), ("cpu_seconds", "s")):
            out.append(f"| {key.replace('_', ' ')} | {x[key]:.1f} {unit} | {y[key]:.1f} {unit} "
                       f"| {ratio(x[key], y[key])} |")  # fmt: skip
        out.append(f"| average CPU utilization | {x['cpu_utilization']:.0%} | "
                   f"{y['cpu_utilization']:.0%} | |")  # fmt: skip
    return "\n".join(out)


def stamp() -> None:
    """Copy stdin to stdout, each line prefixed with the epoch seconds it arrived at."""
    for line in sys.stdin:
        sys.stdout.write(f"{time.time():.2f} {line}")
        sys.stdout.flush()


def _cpu_seconds(pid: int) -> float:
    """CPU seconds of a running process and of the children it has waited for (/proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    ticks = sum(int(fields[i]) for i in (11, 12, 13, 14))  # utime stime cutime cstime
    return ticks / os.sysconf("SC_CLK_TCK")


def _last_write(stage: str) -> float | None:
    """When a stage of the finished run last wrote one of its outputs (epoch seconds), from the
    outputs dvc.lock records for it; None where it records none that exist."""
    lock_file, name = REPO / "dvc.lock", stage
    if ":" in stage:  # paper/dvc.yaml:report
        pipeline, name = stage.split(":", 1)
        lock_file = REPO / Path(pipeline).with_suffix(".lock")
    if not lock_file.is_file():
        return None
    entry = (yaml.safe_load(lock_file.read_text()).get("stages") or {}).get(name) or {}
    times = []
    for out in entry.get("outs", []):
        path = lock_file.parent / out["path"]
        files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
        times += [f.stat().st_mtime for f in files]
    return max(times, default=None)


def run_and_time(command: list[str]) -> tuple[list[dict[str, float | str]], dict[str, float]]:
    """Run a `dvc repro` (or `make repro`) and time it: each stage from its "Running stage"
    line to the next, with its CPU seconds where the command is dvc itself (the stages run one
    after another, so the process's waited-for children are that stage's command), otherwise
    to its outputs' last write; the whole run's wall and CPU seconds (all descendants) and so
    its average CPU utilization."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start, epoch = time.perf_counter(), time.time()
    proc = subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)  # fmt: skip
    per_stage = Path(command[0]).name == "dvc"
    starts: list[tuple[str, float, float]] = []
    assert proc.stdout is not None
    for line in proc.stdout:
        sys.stdout.write(line)
        match = re.search(r"Running stage '([^']+)'", line)
        if match:
            cpu = _cpu_seconds(proc.pid) if per_stage else float("nan")
            starts.append((match.group(1), time.perf_counter(), cpu))
    code = proc.wait()
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if code:
        sys.exit(f"error: {' '.join(command)} failed (exit status {code})")
    ends = [(t, c) for _, t, c in starts[1:]] + [(start + wall, cpu)]
    rows: list[dict[str, float | str]] = []
    for (name, t, c), (end, c_end) in zip(starts, ends, strict=True):
        began = t - start
        if not per_stage:
            written = _last_write(name)
            if written is not None and written - epoch >= began:
                end = start + (written - epoch)
        row: dict[str, float | str] = {"stage": name, "seconds": round(end - t, 1)}
        if per_stage:
            row["cpu_seconds"] = round(c_end - c, 1)
        else:
            row["from"], row["to"] = round(began, 1), round(end - start, 1)
        rows.append(row)
    return rows, {"wall_seconds": round(wall, 1), "cpu_seconds": round(cpu, 1),
                  "cpu_utilization": round(cpu / wall, 3)}  # fmt: skip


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
    parser.add_argument("--run", help="run and time this command, e.g. 'dvc repro' or 'make repro'")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"),
                        help="two --json files of timed runs, side by side")  # fmt: skip
    args = parser.parse_args()
    if args.compare:
        before, after = (json.loads(p.read_text()) for p in args.compare)
        print(compare(before, after))
        return
    if args.stamp:
        return stamp()
    if not args.log and not Path.cwd().resolve().is_relative_to(REPO):
        # Called from another checkout by path, it would run (and rewrite) this one's pipeline.
        parser.error(
            f"it runs the pipeline of the checkout it lies in, {REPO}, and the current folder "
            f"is outside it: run that checkout's own scripts/stage_times.py"
        )
    if args.run:
        rows, whole = run_and_time(shlex.split(args.run))
        print(table(rows))
        print(f"\n{args.run}: {whole['wall_seconds']:.1f} s wall, {whole['cpu_seconds']:.1f} s "
              f"CPU, {whole['cpu_utilization']:.0%} average CPU utilization")  # fmt: skip
        if args.json:
            args.json.write_text(json.dumps({"stages": rows, "run": whole}, indent=2))
        return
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
        seconds, cpu, code = _timed(["dvc", "repro", "--force", "--single-item", stage])
        rows.append({"stage": stage, "seconds": round(seconds, 1), "cpu_seconds": round(cpu, 1)})
        print(f"{stage:<45} {seconds:8.1f} s {cpu / seconds:5.0%} CPU"
              f"{'  FAILED' if code else ''}", flush=True)  # fmt: skip
        if code:
            sys.exit(f"error: {stage} failed; the times above are complete")
    overhead, _, _ = _timed(["dvc", "repro", "--single-item", stages[0]])
    print(table(rows))
    print(f"\nDVC's own time per call (a stage with nothing to do): {overhead:.1f} s, "
          f"included in every row above")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps({"stages": rows, "dvc_per_call": overhead}, indent=2))


if __name__ == "__main__":
    main()
