"""The README's bench table, written from a committed `hexapod bench --json` report (never copied by hand).

    hexapod bench --json bench/results/bench.json      # one full run
    python -m bench.readme_table [--report PATH]        # rewrite the README's table from that report

tests/unit/test_bench_table.py checks that the README's block is this rendering of the committed report and
that the report's ratios and verdicts follow from its own numbers.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bench.figures import value_text
from components import doc_blocks

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "bench" / "results" / "bench.json"
README = ROOT / "README.md"
KIND, MARKER = "bench", "table"


def _verdict(figure: dict) -> str:
    if figure["below_noise"]:
        return "below noise"
    return {True: "yes", False: "**no**", None: ""}[figure["met"]]


def machine_line(report: dict) -> str:
    """When and where the report was measured, and how busy the machine was."""
    load = report.get("load_average")
    busy = (f"; load average {load['before']:.2f} before and {load['after']:.2f} after the run (1 min, "
            f"{report.get('cpus', '?')} cores)" if load else "")
    return f"One run on {report['date']} ({report['machine']}, Python {report['python']}){busy}:"


def markdown_table(report: dict) -> str:
    """The report's figures as a markdown table, preceded by the machine line."""
    rows = ["| figure | ours | baseline | ratio | target | met |", "|---|---|---|---|---|---|"]
    for f in report["figures"]:
        rows.append(f"| {f['name']} | {value_text(f)} | {f['baseline']:.4g} ({f['baseline_name']}) | {f['ratio']:.3g} "
                    f"| {f['target']} | {_verdict(f)} |")
    return machine_line(report) + "\n\n" + "\n".join(rows)


def write(report_path: Path = REPORT, readme: Path = README) -> None:
    report = json.loads(report_path.read_text())
    readme.write_text(doc_blocks.replace(readme.read_text(), KIND, MARKER, markdown_table(report)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.readme_table", description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, default=REPORT, help=f"a bench --json report (default {REPORT})")
    args = parser.parse_args(argv)
    write(args.report)
    print(f"README.md: bench table from {args.report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
