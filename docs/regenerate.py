#!/usr/bin/env python3
"""Regenerates every generated table of docs/results.md (and docs/bench/) from the commands
that make them, in place.

    cargo build --release --workspace --locked     # once: the planner binary this runs
    python3 docs/regenerate.py                     # the tables from planner runs
    python3 docs/regenerate.py --benches           # also the `cargo bench` tables (slow)

A generated block in a Markdown file is

    <!-- generated: KIND ARGS -->
    ...the table, replaced on every run...
    <!-- end generated -->

and the prose around it is left as it is. KIND is one of:

- `compare ARGS [; ARGS ...]`: `planner compare ARGS`, the tables of several runs joined
  under one header;
- `movingai MAP SCEN [; MAP SCEN ...]`: `planner movingai --json`, one row per map;
- `bench-suite`: `planner bench --suite launch/scenarios`, written to docs/bench/
  (results.csv, results.md, and the figures already there); the block gets its first line;
- `barn [FLAGS]`: the 50 BARN worlds of the data folder (APF_DATA, else ../shared/barn),
  imported (`--occlusion` and `--robot NAME` among FLAGS go to the import) and benched with
  the other FLAGS; the block gets the BARN table of the bench;
- `calibration [FLAGS]`: as `barn`, with `--noise-std M` also going to the import; the block
  gets the bench's calibration of `dwa` against the organisers' Gazebo runs;
- `barn-split`: the same three BARN runs (defaults; barn.toml; barn.toml with occlusion), split
  into all 50 worlds and the 25 held out from the parameter choice (index 150 to 294);
- `cargo-bench PACKAGE BENCH`: the Markdown tables that `cargo bench -p PACKAGE --bench BENCH`
  prints (only with --benches; otherwise the block is left as it is).

A block whose data is missing (no BARN folder) is left as it is, and the script says so. The
results of planner runs do not depend on the build profile (the core is deterministic and
uses no fast-math), but the compute columns do: use the release build for the published files.
"""

import argparse
import csv
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"^(<!-- generated: (.*?) -->\n)(.*?)^(<!-- end generated -->)", re.S | re.M)


class Skip(Exception):
    """A block that cannot be regenerated here (missing data, benches not asked for)."""


def planner_bin(arg):
    if arg:
        return Path(arg)
    for profile in ["release", "debug"]:
        p = ROOT / "target" / profile / "planner"
        if p.exists():
            return p
    sys.exit("no planner binary: run `cargo build --release --workspace --locked` first")


def run(cmd, **kw):
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, **kw)
    if out.returncode not in (0, 1):
        sys.exit(f"{' '.join(map(str, cmd))}: exit {out.returncode}\n{out.stderr}")
    return out.stdout


def join_tables(outputs):
    """Tables of several runs under the first one's header."""
    lines = []
    for i, text in enumerate(outputs):
        rows = [l for l in text.splitlines() if l.startswith("|")]
        lines.extend(rows if i == 0 else rows[2:])
    return "\n".join(lines) + "\n"


class Regenerator:
    def __init__(self, planner, benches, data):
        self.planner = planner
        self.benches = benches
        self.data = data
        self.tmp = Path(tempfile.mkdtemp(prefix="apf-results-"))
        self.barn_runs = {}

    def compare(self, args):
        return join_tables(
            run([self.planner, "compare", *a.split()]) for a in args.split(";")
        )

    def movingai(self, args):
        import json

        rows = ["| map | problems | mismatches | max abs error |", "|---|---:|---:|---:|"]
        for pair in args.split(";"):
            m, s = pair.split()
            r = json.loads(run([self.planner, "movingai", "--map", m, "--scen", s, "--json"]))
            name = "/".join(Path(m).with_suffix("").parts[-2:])
            err = re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{r['max_abs_error']:.1e}").replace("e+", "e")
            rows.append(f"| `{name}` | {r['problems']} | {r['mismatches']} | {err} |")
        return "\n".join(rows) + "\n"

    def bench_suite(self, _args):
        out = self.tmp / "bench"
        run([self.planner, "bench", "--suite", "launch/scenarios", "--out", out])
        dest = ROOT / "docs/bench"
        for f in ["results.csv", "results.md"]:
            shutil.copy(out / f, dest / f)
        for svg in (dest / "svg").glob("*.svg"):
            shutil.copy(out / "svg" / svg.name, svg)
        first = (out / "results.md").read_text().split("\n\n")[1]
        return first.strip() + "\n"

    def barn_folder(self):
        base = Path(self.data) if self.data else ROOT.parent / "shared"
        folder = base / "barn"
        if not (folder / "world_6.world").exists():
            raise Skip(f"no BARN data folder at {folder}")
        return folder

    def barn_run(self, flags):
        key = " ".join(flags)
        if key in self.barn_runs:
            return self.barn_runs[key]
        # The import's flags (--occlusion, --robot NAME); the rest go to the bench.
        import_flags, bench_flags, rest = [], [], list(flags)
        while rest:
            f = rest.pop(0)
            if f == "--occlusion":
                import_flags.append(f)
            elif f in ("--robot", "--noise-std"):
                import_flags += [f, rest.pop(0)]
            else:
                bench_flags.append(f)
        suite = self.tmp / ("barn" + "".join(import_flags).replace("-", "_").replace(".", "_"))
        if not suite.exists():
            cmd = [self.planner, "import", "barn", self.barn_folder(), "--out", suite]
            run(cmd + import_flags)
        out = self.tmp / f"bench-barn-{len(self.barn_runs)}"
        run([self.planner, "bench", "--suite", suite, "--out", out, *bench_flags])
        self.barn_runs[key] = out
        return out

    def barn(self, args):
        out = self.barn_run(args.split())
        md = (out / "results.md").read_text()
        at = md.index("## BARN")
        section = md[at:].split("\n## ", 1)[0]
        rows = [l for l in section.splitlines() if l.startswith("|")]
        return "\n".join(rows) + "\n"

    def calibration(self, args):
        out = self.barn_run(args.split())
        md = (out / "results.md").read_text()
        if "## Calibration" not in md:
            raise Skip("the bench wrote no calibration (no `dwa` runs on BARN worlds?)")
        at = md.index("## Calibration")
        body = md[at:].split("\n", 1)[1]
        return body.strip("\n") + "\n"

    def barn_split(self, _args):
        runs = [
            ("defaults", []),
            ("barn.toml", ["--params", "launch/params/barn.toml"]),
            ("barn.toml, occlusion", ["--params", "launch/params/barn.toml", "--occlusion"]),
        ]
        tables = []
        algorithms = []
        for _, flags in runs:
            out = self.barn_run(flags)
            with open(out / "results.csv", newline="") as f:
                rows = list(csv.DictReader(f))
            for r in rows:
                if r["algorithm"] not in algorithms:
                    algorithms.append(r["algorithm"])
            tables.append(rows)
        head = "| algorithm |" + "".join(
            f" {name}: success (all 50) | held-out 25 |" for name, _ in runs
        )
        lines = [head, "|---|" + "---:|---:|" * len(runs)]
        for a in algorithms:
            cells = []
            for rows in tables:
                mine = [r for r in rows if r["algorithm"] == a]
                held = [r for r in mine if int(r["scenario"].split("-")[1]) >= 150]
                ok = sum(r["outcome"] == "reached" for r in mine)
                coll = sum(r["outcome"] == "collision" for r in mine)
                metric = sum(float(r["barn_metric"]) for r in mine) / max(len(mine), 1)
                held_ok = sum(r["outcome"] == "reached" for r in held)
                cells.append(
                    f"{ok} ({100 * ok / max(len(mine), 1):.0f} %), {coll} coll., metric {metric:.3f}"
                )
                cells.append(f"{held_ok} ({100 * held_ok / max(len(held), 1):.0f} %)")
            lines.append(f"| {a} | " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def cargo_bench(self, args):
        if not self.benches:
            raise Skip("the `cargo bench` tables need --benches")
        package, bench = args.split()
        text = run(["cargo", "bench", "--locked", "-p", package, "--bench", bench])
        # Every table the bench prints, a blank line between two.
        tables, rows = [], []
        for line in text.splitlines() + [""]:
            if line.startswith("|"):
                rows.append(line)
            elif rows:
                tables.append("\n".join(rows))
                rows = []
        return "\n\n".join(tables) + "\n"

    def block(self, spec):
        kind, _, args = spec.partition(" ")
        return getattr(self, kind.replace("-", "_"))(args.strip())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--planner", help="the planner binary (default: target/release/planner)")
    ap.add_argument("--benches", action="store_true", help="also run the cargo benches")
    ap.add_argument("--data", default=os.environ.get("APF_DATA"), help="the data folder")
    ap.add_argument(
        "--only",
        help="regenerate only the blocks whose command contains this (ending in `$`: is this)",
    )
    ap.add_argument("files", nargs="*", default=["docs/results.md"])
    a = ap.parse_args()
    gen = Regenerator(planner_bin(a.planner), a.benches, a.data)
    for name in a.files:
        path = ROOT / name
        text = path.read_text()

        def replace(m):
            spec = m.group(2)
            if a.only and not (
                spec == a.only[:-1] if a.only.endswith("$") else a.only in spec
            ):
                return m.group(0)
            try:
                body = gen.block(spec)
                print(f"{name}: regenerated `{spec}`")
            except Skip as why:
                print(f"{name}: left `{spec}` as it is: {why}")
                body = m.group(3)
            return m.group(1) + body + m.group(4)

        path.write_text(BLOCK.sub(replace, text))
    shutil.rmtree(gen.tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
