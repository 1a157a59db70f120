"""Tabulate scripts/background_share_study.sh: per case, C_D, its pressure and viscous parts, the
background pressure's share of the pressure part (cd_background, zero in the continuum), C_D with
that share taken out (the force of the gauge pressure P - P_b), and both against the reference.
Prints Markdown; writes OUT/background_share.json.

    python scripts/background_share_table.py OUT
"""
import json
import sys
from pathlib import Path


def main(out: Path) -> int:
    rows = []
    for folder in sorted(p for p in out.iterdir() if p.is_dir() and (p / "summary.json").exists()):
        s = json.loads((folder / "summary.json").read_text())
        if s["status"] != "ok" or s.get("cd_background") is None:
            continue
        scene = s["scene"]
        compared = s["compared_with"]   # the run's own reference (taichi_sph_apps.references.reference_for)
        cd_ref, source = sum(compared["values"]["cd"]) / 2, compared["name"]
        gauge = s["cd"] - s["cd_background"]
        rows.append({"case": folder.name, "d_over_dp": scene["body"]["diameter"] / scene["dp"], "cd": s["cd"],
                     "cd_pressure": s["cd_pressure"], "cd_viscous": s["cd_viscous"],
                     "cd_background": s["cd_background"], "cd_gauge": gauge, "cd_reference": cd_ref,
                     "reference": source, "err_cd": s["cd"] / cd_ref - 1, "err_cd_gauge": gauge / cd_ref - 1,
                     "cl_background_rms": s.get("cl_background_rms"), "cl_rms": s["cl_rms"],
                     "st": s.get("st"), "dt_s": s["dt_s"], "wall_time_s": s["wall_time_s"]})
    print("| case | D/dp | C_D | pressure | viscous | P_b share | C_D without it | reference | error | error "
          "without it | C_L rms | its P_b share's rms | wall s |")
    print("|---|" + "---|" * 12)
    for r in rows:
        print(f"| {r['case']} | {r['d_over_dp']:g} | {r['cd']:.4f} | {r['cd_pressure']:.4f} | "
              f"{r['cd_viscous']:.4f} | {r['cd_background']:+.4f} | {r['cd_gauge']:.4f} | "
              f"{r['cd_reference']:.4f} | "
              f"{100 * r['err_cd']:+.1f} % | {100 * r['err_cd_gauge']:+.1f} % | {r['cl_rms']:.4f} | "
              f"{r['cl_background_rms']:.4f} | {r['wall_time_s']:.0f} |")
    (out / "background_share.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/background_share")))
