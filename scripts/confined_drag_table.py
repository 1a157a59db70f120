"""Tabulate the confined-drag study of scripts/confined_drag_study.sh: for each D/dp and c0, the
mean C_D with its pressure and viscous parts, St, the C_L amplitude, their errors against the
Schafer-Turek 2D-2 references, the largest Mach number and density error, and the wall time;
a variant of the base case (a folder D<n>_c<f>_<variant>) is named in its own column.
Prints Markdown; writes OUT/confined_drag.json.

    python scripts/confined_drag_table.py OUT
"""
import json
import sys
from pathlib import Path

from taichi_sph_apps.validation_io import run_wall_time


def _why_not_compared(summary: dict) -> str | None:
    """Why a finished run has no errors against the benchmark (None when it has them): its scene is
    not the benchmark's channel (the reference is matched on geometry, apps/references.py)."""
    if summary.get("compared_with") or summary.get("status") != "ok":
        return None
    domain, body = summary["scene"]["domain"], summary["scene"]["body"]
    return (f"not the benchmark's channel: {domain['length']:g} m long with the cylinder at x = "
            f"{body['center_x']:g} m (2D-2: 2.2 m, x = 0.2 m)")


def main(out: Path) -> int:
    rows = []
    for folder in sorted(out.glob("D*_c*")):
        if not folder.is_dir() or not (folder / "summary.json").exists():
            continue
        s = json.loads((folder / "summary.json").read_text())
        n, _, rest = folder.name[1:].partition("_c")
        f, _, variant = rest.partition("_")
        stab = s.get("stability") or {}
        rows.append({"d_over_dp": float(n), "c0_factor": float(f), "variant": variant or None,
                     "status": s["status"], "cd": s["cd"],
                     "cd_pressure": s["cd_pressure"], "cd_viscous": s["cd_viscous"], "st": s.get("st"),
                     "cl_amplitude": s["cl_amplitude"], "cl_amplitude_band": s.get("cl_amplitude_band"),
                     "errors": (s.get("compared_with") or {}).get("errors", {}),
                     "cl_compared_as": ((s.get("compared_with") or {}).get("compared_as") or {}).get(
                         "cl_amplitude", "cl_amplitude"),
                     "max_mach": stab.get("max_mach"), "max_density_error": stab.get("max_density_error"),
                     "wall_time_s": run_wall_time(s)[0], "particles": s["particles"],
                     "device": s.get("device"), "not_compared": _why_not_compared(s)})

    def pct(x, row):
        return ("n/c" if row["not_compared"] else "–") if x is None else f"{100 * x:+.1f} %"

    def num(x, fmt):
        return "–" if x is None else format(x, fmt)
    print("| D/dp | c0 | variant | C_D | error | pressure | viscous | St | error | C_L amp. | error "
          "| max Mach | max density error | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sorted(rows, key=lambda r: (r["d_over_dp"], r["c0_factor"], r["variant"] or "")):
        e = r["errors"]
        print(f"| {r['d_over_dp']:g} | {r['c0_factor']:g} U | {r['variant'] or 'base'} | {r['cd']:.4f} | "
              f"{pct(e.get('cd'), r)} | "
              f"{r['cd_pressure']:.4f} | {r['cd_viscous']:.4f} | {num(r['st'], '.4f')} | "
              f"{pct(e.get('st'), r)} | "
              f"{r[r['cl_compared_as']]:.3f} | {pct(e.get('cl_amplitude'), r)} | "
              f"{num(r['max_mach'], '.3f')} | "
              f"{num(r['max_density_error'], '.4f')} | {r['wall_time_s']:.0f} |")
    for r in rows:
        if r["not_compared"]:
            variant = f"_{r['variant']}" if r["variant"] else ""
            name = f"D{r['d_over_dp']:g}_c{r['c0_factor']:g}{variant}"
            print(f"\nn/c, {name}: not compared, {r['not_compared']}.")
    (out / "confined_drag.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/confined_drag")))
