"""Tabulate runs of the steady wake's quietest setting (scripts/quiet_setting_study.sh, and the
lift-noise study's case h2_shiftref_delta02 at Re 20) beside the accurate scheme's ladder rung of
the same Re at D/dp 12.5 (assets/validation/validation.json, report.md section 6): the mean C_D
with its pressure and viscous parts, St, the C_L amplitude (half peak-to-peak, as the ladder
reports it, and the shedding band's amplitude where the run has one), the steady recirculation
length L/D from the final state, each with its error against the mesh-converged OpenFOAM solution
of the free-slip channel (apps/references.py), and the wall time. Prints Markdown; writes
quiet_setting.json beside the first run folder.

    python scripts/quiet_setting_table.py RUN_FOLDER... [--ladder assets/validation/validation.json]
"""
import argparse
import json
import sys
from pathlib import Path


from taichi_sph.scene import scene_from_dict
from taichi_sph_apps.references import CHANNEL_FREESLIP
from taichi_sph_apps.validation_cases import SHEDDING_RE
from taichi_sph_apps.validation_io import load_state, run_wake_length, run_wall_time

KEYS = ("cd", "cd_pressure", "cd_viscous", "st", "cl_amplitude", "cl_amplitude_band", "wake_length")


def _errors(row: dict) -> dict:
    """Relative errors of the row's values against the OpenFOAM channel of its Re (None where
    either side is missing)."""
    ref = CHANNEL_FREESLIP.get(row["re"], {})
    ref = {**ref, "cl_amplitude_band": ref.get("cl_amplitude")}   # both amplitudes against the one value
    return {k: (row[k] / ref[k] - 1.0 if row.get(k) is not None and ref.get(k) else None) for k in KEYS}


def quiet_row(folder: Path) -> dict:
    s = json.loads((folder / "summary.json").read_text())
    if s["status"] != "ok":
        raise SystemExit(f"error: {folder} did not finish: {s['status']} ({s.get('reason')})")
    scene = scene_from_dict(s["scene"])
    re_ = int(round(scene.reynolds))
    shedding = s.get("st") is not None
    row = {"case": folder.name, "setting": "quiet", "re": re_, "cd": s["cd"],
           "cd_pressure": s["cd_pressure"], "cd_viscous": s["cd_viscous"], "st": s.get("st"),
           "cl_amplitude": s["cl_amplitude"], "cl_amplitude_band": s.get("cl_amplitude_band"),
           "wake_length": None, "wall_time_s": run_wall_time(s)[0], "device": s.get("device")}
    if re_ < SHEDDING_RE and not shedding:
        row["wake_length"], _ = run_wake_length(s, lambda: load_state(folder), scene)
    return row


def ladder_row(ladder: dict, re_: int) -> dict | None:
    """The accurate scheme's D/dp 12.5 rung of the ladder at this Re (None where there is none)."""
    for level in ladder.get(str(re_), {}).get("levels", []):
        if level.get("d_over_dp") == 12.5 and level.get("status") == "ok":
            return {"case": level["case"], "setting": "ladder", "re": re_,
                    **{k: level.get(k) for k in KEYS}, "wall_time_s": level.get("wall_time_s"),
                    "device": None}
    return None


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--ladder", type=Path, default=Path("assets/validation/validation.json"))
    a = p.parse_args(argv)
    missing = [str(f) for f in a.runs if not (f / "summary.json").is_file()]
    if missing or not a.ladder.is_file():
        print(f"error: no summary.json in {', '.join(missing)}" if missing
              else f"error: no ladder file {a.ladder}", file=sys.stderr)
        return 2
    ladder = json.loads(a.ladder.read_text())["accurate"]["ladder"]
    rows = []
    for folder in a.runs:
        quiet = quiet_row(folder)
        rows += [r for r in (ladder_row(ladder, quiet["re"]), quiet) if r is not None]
    for r in rows:
        r["errors"] = _errors(r)

    def cell(r, k, fmt):
        v, e = r.get(k), r["errors"].get(k)
        return ("–" if v is None else format(v, fmt)) + " | " + ("–" if e is None else f"{100 * e:+.1f} %")
    print("| Re | setting | C_D | error | pressure | error | viscous | error | St | error "
          "| C_L half p2p | error | C_L band amp. | error | L/D | error | wall s |")
    print("|---|---|" + "---|" * 15)
    for r in rows:
        wall = "–" if r["wall_time_s"] is None else f"{r['wall_time_s']:.0f}"
        print(f"| {r['re']} | {r['setting']} | {cell(r, 'cd', '.4f')} | {cell(r, 'cd_pressure', '.4f')} | "
              f"{cell(r, 'cd_viscous', '.4f')} | {cell(r, 'st', '.4f')} | {cell(r, 'cl_amplitude', '.3f')} | "
              f"{cell(r, 'cl_amplitude_band', '.3f')} | {cell(r, 'wake_length', '.3f')} | {wall} |")
    (a.runs[0].parent / "quiet_setting.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
