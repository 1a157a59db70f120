"""``taichi-sph validate [--quick] [--out DIR] [--jobs N] [--arch ...]``: run the validation cases
and write DIR/report.md, DIR/validation.json and the plots (case outputs under DIR/cases/)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from taichi_sph.devices import ARCHES


def add_validate_parser(sub) -> None:
    p = sub.add_parser("validate", help="run the validation cases and write a report")
    p.add_argument("--quick", action="store_true", help="the reduced set (coarse, short; about 10 min on 2 cores)")
    p.add_argument("--out", type=Path, default=None,
                   help="report folder (default: validation-quick or validation in the current folder)")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="cases run side by side")
    p.add_argument("--arch", default="cpu", choices=ARCHES)
    p.add_argument("--report-only", action="store_true", help="write the report from the finished cases, run nothing")


def main_validate(args) -> int:
    from .validation_cases import build_cases, cached_summary, run_cases
    from .validation_report import write_report
    if args.jobs < 1:
        print("taichi-sph: error: --jobs must be at least 1", file=sys.stderr)
        return 2
    out = args.out or Path("validation-quick" if args.quick else "validation")
    cases = build_cases(quick=args.quick)
    if args.report_only:
        results = {c.name: s for c in cases if (s := cached_summary(c, out)) is not None}
    else:
        print(f"taichi-sph validate: {len(cases)} cases, {args.jobs} at a time, into {out}", file=sys.stderr,
              flush=True)
        try:
            results = run_cases(cases, out, args.jobs, args.arch)
        except KeyboardInterrupt:
            print("taichi-sph validate: interrupted; finished cases are kept and reused by the next run",
                  file=sys.stderr)
            return 130
    path = write_report(cases, results, out, args.quick)
    # exit 0 only when every case behaved as declared: ok, or its declared divergence, or (long
    # cases on this machine) not run
    wrong = [f"{c.name} ({c.outcome(results)}, declared {c.meta.get('expect', 'ok')})" for c in cases
             if not c.as_declared(results)]
    findings = [f"{c.name} {c.meta['expect']}: {c.meta.get('expect_why', '')}" for c in cases
                if c.meta.get("expect") and c.as_declared(results)]
    print(f"wrote {path}, {out / 'validation.json'} and the plots")
    for line in findings:
        print(f"  as declared, {line}")
    if wrong:
        print(f"not as declared: {', '.join(wrong)}")
    return 0 if not wrong else 3
