"""The validation report's figures (matplotlib, headless): error against run time for the paper scheme and
the analytic scenes, the statistical error against the averaging window, and both schemes' errors against
run time. Each figure is drawn from the report's data only and written as a PNG beside report.md.
"""
from __future__ import annotations

from pathlib import Path


def _legend(ax, fontsize: int) -> None:
    """The axes' legend, or a note that no run is drawn there (a partial report: no finished runs)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=fontsize)
    else:
        ax.text(0.5, 0.5, "no finished runs", transform=ax.transAxes, ha="center", va="center",
                fontsize=fontsize)


def _save(fig, plt, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _plot_error_vs_runtime(data: dict, out: Path, machine: str, plt) -> str:
    """|error| of the paper ladder against wall time (left), the analytic scenes' L2 error (right)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for re_, block in data["ladder"].items():
        pts = [(r["wall_time_s"], abs(r["err_cd"]), r["d_over_dp"]) for r in block["levels"]
               if r.get("err_cd") is not None and r.get("wall_time_s")]
        if pts:
            t, e, n = zip(*pts)
            axes[0].loglog(t, e, "o-", label=f"C_D, Re {re_}")
            for ti_, ei, ni in pts:
                axes[0].annotate(f"D/dp={ni:g}", (ti_, ei), fontsize=7, xytext=(3, 3),
                                 textcoords="offset points")
        pts = [(r["wall_time_s"], abs(r["err_st"])) for r in block["levels"]
               if r.get("err_st") is not None and r.get("wall_time_s")]
        if pts:
            t, e = zip(*pts)
            axes[0].loglog(t, e, "s--", label=f"St, Re {re_}")
    axes[0].set_xlabel("wall-clock time of the run [s]")
    axes[0].set_ylabel("|relative error| vs OpenFOAM (free-slip channel)")
    axes[0].set_title("Paper scheme: error against run time")
    axes[0].grid(True, which="both", alpha=0.3)
    _legend(axes[0], 8)
    for group, marker in (("poiseuille", "o"), ("taylor_green", "s")):
        for pairs, block in data.get(group, {}).items():
            pts = [(r["wall_time_s"], r["l2_error"]) for r in block["levels"]
                   if r.get("l2_error") and r.get("wall_time_s")]
            if pts:
                t, e = zip(*pts)
                axes[1].loglog(t, e, marker + "-", label=f"{group}, viscosity on {pairs} pairs")
    axes[1].set_xlabel("wall-clock time of the run [s]")
    axes[1].set_ylabel("relative L2 velocity error")
    axes[1].set_title("Analytic scenes: error against run time")
    axes[1].grid(True, which="both", alpha=0.3)
    _legend(axes[1], 8)
    fig.suptitle(f"taichi_sph validation, {machine}", fontsize=8)
    return _save(fig, plt, out / "error_vs_runtime.png")


def _plot_averaging_window(data: dict, out: Path, plt) -> str:
    """Spread of mean C_D and St against the window length T, with the 1 % line; the axis names the
    time scale D/U of the paper table's scene."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for re_, stats in data["window_statistics"].items():
        rows = stats["windows"]
        if rows:
            ax.loglog([r["window_s"] for r in rows], [r["cd_rel_error"] for r in rows], "o-",
                      label=f"mean C_D, Re {re_}")
            st_rows = [r for r in rows if r.get("st_rel_error")]
            if st_rows:
                ax.loglog([r["window_s"] for r in st_rows], [r["st_rel_error"] for r in st_rows], "s--",
                          label=f"St, Re {re_}")
    ax.axhline(0.01, color="k", lw=0.8, ls=":")
    scale = data.get("context", {}).get("paper_table", {}).get("time_scale_s")
    ax.set_xlabel("averaging window T [s]" + (f"  (D/U = {scale:g} s)" if scale else ""))
    ax.set_ylabel("relative statistical error (spread of window values)")
    ax.set_title("Statistical error against the averaging window (paper table runs)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    _legend(ax, 8)
    return _save(fig, plt, out / "averaging_window.png")


def _plot_schemes(data: dict, out: Path, machine: str, plt) -> str | None:
    """|error| of C_D (every ladder Re) and of St (shedding Re) against wall time, both schemes."""
    acc = data.get("accurate")
    if not acc or not any(r.get("wall_time_s") and r.get("err_cd") is not None
                          for b in acc["ladder"].values() for r in b["levels"]):
        return None
    res = sorted(set(data["ladder"]) | set(acc["ladder"]))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = (("paper", data["ladder"], {"marker": "o", "ls": "-"}),
              ("accurate", acc["ladder"], {"marker": "s", "ls": "--", "mfc": "none"}))
    for scheme, ladder, style in styles:
        for re_, block in ladder.items():
            for ax, key, label in ((axes[0], "err_cd", "C_D"), (axes[1], "err_st", "St")):
                pts = [(r["wall_time_s"], abs(r[key]), r["d_over_dp"]) for r in block["levels"]
                       if r.get(key) and r.get("wall_time_s")]
                if not pts:
                    continue
                t, e, n = zip(*pts)
                ax.loglog(t, e, color=f"C{res.index(re_)}", label=f"{scheme} scheme, {label} at Re {re_}",
                          **style)
                for ti_, ei, ni in pts:
                    ax.annotate(f"{ni:g}", (ti_, ei), fontsize=7, xytext=(3, 3), textcoords="offset points")
    for ax, label in ((axes[0], "C_D"), (axes[1], "St")):
        ax.set_xlabel("wall-clock time of the run [s]")
        ax.set_ylabel(f"|relative error| of {label} vs OpenFOAM (free-slip channel)")
        ax.set_title(f"{label}: paper (filled, solid) and accurate (open, dashed) scheme; labels D/dp",
                     fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        if ax.has_data():
            _legend(ax, 7)
    fig.suptitle(f"Error against run time, both schemes, on {machine}", fontsize=8)
    return _save(fig, plt, out / "error_vs_runtime_schemes.png")


def make_plots(data: dict, out: Path, machine: str) -> list[str]:
    """Draw the report's figures into ``out``; the names of the files written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = [_plot_error_vs_runtime(data, out, machine, plt), _plot_averaging_window(data, out, plt)]
    schemes = _plot_schemes(data, out, machine, plt)
    if schemes:
        written.append(schemes)
    return written
