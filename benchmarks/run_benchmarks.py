"""Run the speed benchmarks and write their figures into README.md's speed table.

It runs ``benchmarks/throughput.py`` (both solvers on its three cases, and the
NumPy/SciPy reference of the quasi-static solve) and
``benchmarks/analysis_throughput.py`` (the source study's local study and a
Sobol design), reads the figures they print, and replaces the table between
the markers ``<!-- speed-table:start -->`` and ``<!-- speed-table:end -->`` of
README.md with them.  The table holds the figures and the targets, nothing
about when or where they were measured: that history goes into CHANGELOG.md.

    python benchmarks/run_benchmarks.py            # full runs (several minutes on 2 cores)
    python benchmarks/run_benchmarks.py --quick    # fewer repeats, smaller designs (about 2 min)
    python benchmarks/run_benchmarks.py --quick --print-only   # the table on stdout, README untouched

The benchmarks' own output is passed through, so a reader can see what the
table was made from.  Like them, this script never asserts on time.
After numbagg's ``run_benchmarks.py``, which runs its benchmark suite and prints a
Markdown table of the results.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
README = HERE.parent / "README.md"
START, END = "<!-- speed-table:start -->", "<!-- speed-table:end -->"

# a row of throughput.py's summary: case, solver, 1-core ms/rev, 1-core rev/s, 1-worker rev/s,
# 2-worker rev/s, efficiency %, target rev/s, verdict
_SUMMARY = re.compile(r"^(?P<case>\S.*?)\s+(?P<solver>quasistatic|dynamic)\s+(?P<ms>[\d.]+)\s+[\d.]+\s+[\d.]+\s+"
                      r"(?P<rate>[\d.]+)\s+(?P<efficiency>[\d.]+)%\s+(?P<target>\d+)\s+(?:PASS|BELOW)")
# a line of the NumPy/SciPy reference's verdict (reference_scipy.verdict_line)
_REFERENCE = re.compile(r"^\s+(?P<case>\S.*?)\s+speed ratio\s+(?P<ratio>[\d.]+)x .*worst rel diff (?P<diff>\S+) ")
_RESOLUTION = re.compile(r"^resolution: quasi-static (?P<quasistatic>\d+) and dynamic (?P<dynamic>\d+) steps")
_SHORT = re.compile(r"up to (?P<cores>[\d.]+) cores short")
_ANALYSIS_STEPS = re.compile(r"quasi-static solver at (?P<steps>\d+) steps per crank revolution")
_LOCAL = re.compile(r"the source's 1,200-run study would take (?P<seconds>[\d.]+) s")
_SOBOL = re.compile(r"N = 1024 \(12,288 runs\) would take (?P<seconds>[\d.]+) s")


def run(script: str, arguments: list[str]) -> str:
    """Run a benchmark script from the repository root; echo and return its output."""
    command = [sys.executable, str(HERE / script), *arguments]
    print("$", " ".join(command[1:]), flush=True)
    completed = subprocess.run(command, cwd=HERE.parent, capture_output=True, text=True)
    sys.stdout.write(completed.stdout)
    if completed.returncode != 0:
        sys.stderr.write(completed.stderr)
        raise SystemExit(f"{script} failed with exit status {completed.returncode}")
    return completed.stdout


def parse_throughput(text: str) -> tuple[dict, dict, dict]:
    """The summary rows {(case, solver): (ms per revolution, rev/s on 2 workers, efficiency %,
    target rev/s)}, the resolutions {solver: steps per crank revolution, "short": cores that
    other processes took from the benchmark}
    and the reference rows {case: (speed ratio, worst relative metric difference)}."""
    summary, reference, steps = {}, {}, {}
    for line in text.splitlines():
        if match := _RESOLUTION.match(line):
            steps = {"quasistatic": int(match["quasistatic"]), "dynamic": int(match["dynamic"])}
        elif match := _SUMMARY.match(line):
            summary[match["case"], match["solver"]] = (float(match["ms"]), float(match["rate"]),
                                                       float(match["efficiency"]), int(match["target"]))
        elif match := _SHORT.search(line):
            steps["short"] = float(match["cores"])
        elif match := _REFERENCE.match(line):
            reference[match["case"]] = (float(match["ratio"]), float(match["diff"]))
    if not summary:
        raise SystemExit("throughput.py printed no summary rows")
    return summary, steps, reference


def parse_analyses(text: str) -> dict:
    """The projected times (s) of the source's 1,200-run local study and of a Sobol N = 1024 design,
    and the resolution they ran at ("steps")."""
    out = {}
    for key, pattern in (("local", _LOCAL), ("sobol", _SOBOL)):
        if match := pattern.search(text):
            out[key] = float(match["seconds"])
    if match := _ANALYSIS_STEPS.search(text):
        out["steps"] = int(match["steps"])
    return out


def speed_table(summary: dict, steps: dict, reference: dict, analyses: dict, quick: bool) -> str:
    """The README's speed table (Markdown) from the parsed figures."""
    cases = list(dict.fromkeys(case for case, _ in summary))
    header = "| figure | " + " | ".join(cases) + " | target |"
    lines = [header, "|" + " --- |" * (len(cases) + 2)]

    def row(label, values, target=""):
        lines.append(f"| {label} | " + " | ".join(values) + f" | {target} |")

    for solver, name in (("quasistatic", "quasi-static"), ("dynamic", "dynamic")):
        figures = [summary.get((case, solver)) for case in cases]
        if not any(figures):
            continue
        target = next(f[3] for f in figures if f)
        row(f"{name}, {steps.get(solver, '?')} steps/crank rev: ms/rev, 1 core", [f"{f[0]:.1f}" if f else "" for f in figures])
        row(f"{name}: rev/s, 2 cores", [f"{f[1]:.1f}" if f else "" for f in figures], f">= {target}")
    if reference:
        row("NumPy/SciPy reference: times slower", [f"{reference[c][0]:.0f}" if c in reference else "" for c in cases],
            ">= 50")
    blank = [""] * (len(cases) - 1)
    at = f"{analyses.get('steps', '?')} steps, 2 cores"
    if "local" in analyses:
        row(f"source study's local study, 1,200 runs, {at} (s)", [f"{analyses['local']:.0f}", *blank], "60")
    if "sobol" in analyses:
        row(f"Sobol N = 1024, 12,288 runs, {at} (s)", [f"{analyses['sobol']:.0f}", *blank], "300")
    mode = " --quick" if quick else ""
    lines.append("")
    note = (f"Medians, by `python benchmarks/run_benchmarks.py{mode}`; dynamic runs in lockstep batches of 8; "
            "analysis times projected.")
    if steps.get("short", 0.0) > 0.1:
        note += f"  Other processes took up to {steps['short']:.1f} cores: these figures are low."
    lines.append(note)
    return "\n".join(lines)


def replace_table(readme: str, table: str) -> str:
    """README text with the part between the markers replaced by ``table``."""
    start, end = readme.find(START), readme.find(END)
    if start < 0 or end < start:
        raise SystemExit(f"README.md: expected the markers {START} ... {END}")
    return readme[:start + len(START)] + "\n" + table + "\n" + readme[end:]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the benchmarks' quick modes")
    parser.add_argument("--no-analyses", action="store_true", help="skip analysis_throughput.py")
    parser.add_argument("--print-only", action="store_true", help="print the table, leave README.md as it is")
    args = parser.parse_args(argv)
    quick = ["--quick"] if args.quick else []
    summary, steps, reference = parse_throughput(run("throughput.py", quick))
    analyses = {} if args.no_analyses else parse_analyses(run("analysis_throughput.py", quick))
    table = speed_table(summary, steps, reference, analyses, args.quick)
    print("\n" + table)
    if not args.print_only:
        README.write_text(replace_table(README.read_text(), table))
        print(f"\nwritten into {README}")


if __name__ == "__main__":
    main()
