"""The reliability scenarios (tests/reliability/) run and tabulated for docs/reliability.md.

Runs the pytest folder ``--runs`` times with FVS_RELIABILITY_FIGURES set (each scenario's test
appends what it measured, tests/reliability/conftest.py), then prints one Markdown table row
per scenario: the median of each figure over the runs, and how many runs passed.

    python benchmarks/reliability_report.py [--runs 3] [--keep FILE] [-- pytest args]

Columns: cycles and late (the robot's count; for pure runs, the emulator's own state machine
driven cycle by cycle), what was rejected or lost, the largest step sent (camera or TCP, mm /
deg), the largest per-cycle change of the step while the supervisor ramped down (µm), the
largest per-cycle growth of the robot's commanded camera step (µm; the bound is decel·τ² =
8 µm), the time from the end of the fault back to tracking at the speed of before (s), the
true position error at the end of the fault and at the end of the run (mm) and the approach
speed in between (mm/s).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
NUMERIC = (
    "cycles",
    "late",
    "max_step_mm",
    "max_step_deg",
    "max_ramp_um",
    "robot_growth_um",
    "recovery_s",
    "approach_mm_s",
)
COLUMNS = (
    "scenario",
    "runs passed",
    "cycles",
    "late",
    "rejected / lost",
    "max step mm / deg",
    "ramp-down µm/cycle",
    "robot step growth µm",
    "recovery s",
    "error mm (after fault → end)",
    "approach mm/s",
)


def run_once(figures: Path, pytest_args: list[str]) -> int:
    env = {**os.environ, "FVS_RELIABILITY_FIGURES": str(figures)}
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/reliability"]
    return subprocess.run([*cmd, *pytest_args], cwd=ROOT, env=env, check=False).returncode


def median(values: list[Any]) -> Any:
    numbers = [v for v in values if isinstance(v, int | float)]
    if not numbers:
        return None
    m = statistics.median(numbers)
    return round(m, 4) if isinstance(m, float) else m


def fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}" if abs(value) < 1e3 else f"{value:.0f}"
    return str(value)


def table(lines: list[dict[str, Any]]) -> str:
    by_test: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for line in lines:
        by_test[line["test"]].append(line)
    rows = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for runs in by_test.values():
        last = runs[-1]
        med = {key: median([r.get(key) for r in runs]) for key in NUMERIC}
        errors = [r["error_mm"] for r in runs if r.get("error_mm")]
        error = "–"
        if errors:
            error = f"{median([e[0] for e in errors]):.0f} → {median([e[1] for e in errors]):.0f}"
        passed = sum(r["outcome"] == "passed" for r in runs)
        step = "–"
        if med["max_step_mm"] is not None:
            step = f"{med['max_step_mm']:.4f} / {fmt(med['max_step_deg'])}"
        rows.append(
            "| "
            + " | ".join(
                [
                    last["scenario"],
                    f"{passed}/{len(runs)}",
                    fmt(med["cycles"]),
                    fmt(med["late"]),
                    str(last.get("rejected", "–")),
                    step,
                    fmt(med["max_ramp_um"]),
                    fmt(med["robot_growth_um"]),
                    fmt(med["recovery_s"]),
                    error,
                    fmt(med["approach_mm_s"]),
                ]
            )
            + " |"
        )
    return "\n".join(rows)


def extras(lines: list[dict[str, Any]]) -> str:
    """The figures that are not columns, per scenario (last run)."""
    known = {"test", "outcome", "scenario", "rejected", "error_mm", *NUMERIC}
    out = []
    last: dict[str, dict[str, Any]] = {line["test"]: line for line in lines}
    for line in last.values():
        more = {k: v for k, v in line.items() if k not in known}
        if more:
            out.append(f"- {line['scenario']}: " + json.dumps(more, ensure_ascii=False))
    return "\n".join(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--keep", type=Path, help="also write the raw JSON lines here")
    parser.add_argument("pytest_args", nargs="*", help="after --: passed to pytest")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        figures = Path(tmp) / "figures.jsonl"
        codes = [run_once(figures, args.pytest_args) for _ in range(args.runs)]
        lines = [json.loads(line) for line in figures.read_text().splitlines()]
    if args.keep is not None:
        args.keep.write_text("".join(json.dumps(line) + "\n" for line in lines))
    print(f"\n{args.runs} run(s) of tests/reliability, pytest exit codes {codes}\n")
    print(table(lines))
    print("\nOther figures (last run):\n")
    print(extras(lines))
    return 0 if all(code == 0 for code in codes) else 1


if __name__ == "__main__":
    raise SystemExit(main())
