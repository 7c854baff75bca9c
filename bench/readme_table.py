"""The README's bench tables, written from committed results (never copied by hand): the `hexapod bench --json`
report, and the learner's-view sub-step study (bench/learning_substep.py).

    hexapod bench --json bench/results/bench.json                                  # one full run
    python -m bench.learning_substep --json bench/results/learning_substep.json    # the sub-step study
    python -m bench.readme_table [--report PATH]                                    # rewrite both README tables

tests/unit/test_bench_table.py checks that the README's blocks are these renderings of the committed files and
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
SUBSTEP_STUDY = ROOT / "bench" / "results" / "learning_substep.json"
KIND, MARKER = "bench", "table"
SUBSTEP_MARKER = "learning-substep"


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


def substep_table(study: dict) -> str:
    """The learner's-view sub-step study as a markdown table (bench/learning_substep.py defines the columns)."""
    rows = [f"{study['sequences']} random action sequences of {study['steps']} steps of 1 s per scenario; errors "
            f"relative to the reference's spread (tolerance {study['tolerance']:g}).", "",
            "| scenario | sub-step | reference | reward error | return error | return rank correlation "
            "| observation error | ends flipped | verdict | trains at |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for c in study["comparisons"]:
        verdict = {None: "its default", True: "good for training", False: "**not** good for training"}[
            c["good_for_training"]]
        rows.append(f"| {c['scenario']} | {c['sub_step_s'] * 1e3:g} ms | {c['reference_sub_step_s'] * 1e3:g} ms "
                    f"| {c['reward_error']:.4f} | {c['return_error']:.4f} | {c['return_rank_correlation']:.3f} "
                    f"| {c['observation_error']:.4f} | {c['differing_ends']} | {verdict} "
                    f"| {study['shipped_sub_step_s'][c['scenario']] * 1e3:g} ms |")
    return "\n".join(rows)


def write(report_path: Path = REPORT, readme: Path = README, study_path: Path = SUBSTEP_STUDY) -> None:
    text = doc_blocks.replace(readme.read_text(), KIND, MARKER, markdown_table(json.loads(report_path.read_text())))
    text = doc_blocks.replace(text, KIND, SUBSTEP_MARKER, substep_table(json.loads(study_path.read_text())))
    readme.write_text(text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.readme_table", description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, default=REPORT, help=f"a bench --json report (default {REPORT})")
    args = parser.parse_args(argv)
    write(args.report)
    print(f"README.md: bench tables from {args.report} and {SUBSTEP_STUDY}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
