"""The README's bench tables, written from committed results (never copied by hand): the `hexapod bench --json`
report, and the learner's-view sub-step study (bench/learning_substep.py).

    hexapod bench --json bench/results/bench.json --force                                  # one full run
    python -m bench.learning_substep --json bench/results/learning_substep.json    # the sub-step study
    python -m bench.readme_table [--report PATH]                                    # rewrite both README tables

tests/unit/test_bench_table.py checks that the README's blocks are these renderings of the committed files and
that the report's ratios and verdicts follow from its own numbers.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bench.figures import value_text
from bench.suite import GROUPS
from components import doc_blocks
from components.errors import HexapodError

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


def _cell(value: float | None, digits: int = 4) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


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
                    f"| {_cell(c['reward_error'])} | {_cell(c['return_error'])} "
                    f"| {_cell(c['return_rank_correlation'], 3)} "
                    f"| {_cell(c['observation_error'])} | {c['differing_ends']} | {verdict} "
                    f"| {study['shipped_sub_step_s'][c['scenario']] * 1e3:g} ms |")
    return "\n".join(rows)


def _read(path: Path, what: str) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise HexapodError(f"{path}: cannot read {what} ({error})") from None


def write(report_path: Path = REPORT, readme: Path = README, study_path: Path = SUBSTEP_STUDY) -> None:
    """Both README tables from the files; HexapodError for a missing file or a quick or partial report."""
    report = _read(report_path, "the bench report")
    if report.get("quick") or report.get("groups") != [g.name for g in GROUPS]:
        raise HexapodError(f"{report_path}: the README's table needs a full run (hexapod bench --json PATH), not "
                           "--quick or --only")
    text = doc_blocks.replace(readme.read_text(), KIND, MARKER, markdown_table(report))
    text = doc_blocks.replace(text, KIND, SUBSTEP_MARKER, substep_table(_read(study_path, "the sub-step study")))
    readme.write_text(text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.readme_table", description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, default=REPORT, help=f"a bench --json report (default {REPORT})")
    parser.add_argument("--study", type=Path, default=SUBSTEP_STUDY,
                        help=f"a learning_substep --json study (default {SUBSTEP_STUDY})")
    args = parser.parse_args(argv)
    try:
        write(args.report, study_path=args.study)
    except HexapodError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(f"README.md: bench tables from {args.report} and {args.study}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
