"""Command line: ``taichi-sph run [SCENE.toml] [--set KEY=VALUE ...] [--arch ...] [--out DIR]``.

Every error the user can cause is reported in one line with exit status 2, never a traceback.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from taichi_sph.scene import SceneError, load_scene, parse_overrides


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"taichi-sph: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="taichi-sph", description="Weakly compressible SPH of flow past bodies (Taichi).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run a scene headless and report drag")
    run.add_argument("scene", nargs="?", help="scene TOML (default: the paper's cylinder case)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scene key, e.g. --set re=40 --set body.diameter=0.3")
    run.add_argument("--arch", default="auto", choices=("auto", "cpu", "cuda", "vulkan"))
    run.add_argument("--out", type=Path, default=None, help="folder for summary.json and forces.csv")
    sub.add_parser("keys", help="list every scene key with its default")
    from .media_cli import add_render_parser, add_view_parser
    add_render_parser(sub)
    add_view_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command in ("render", "view"):
        from .media_cli import main_render, main_view
        return main_render(args) if args.command == "render" else main_view(args)
    try:
        if args.command == "keys":
            from taichi_sph.scene import Scene, known_keys
            defaults = Scene()
            for key in known_keys():
                value = defaults
                for part in key.split("."):
                    value = getattr(value, part)
                print(f"{key} = {value!r}")
            return 0
        scene = load_scene(args.scene, parse_overrides(args.overrides))
        from taichi_sph.geometry import build_layout
        build_layout(scene)   # geometry errors (spacing not dividing the box) before Taichi starts
    except (SceneError, ValueError) as exc:
        print(f"taichi-sph: error: {exc}", file=sys.stderr)
        return 2
    from taichi_sph.runtime import init_taichi
    try:
        arch = init_taichi(args.arch)
    except (RuntimeError, ValueError) as exc:
        print(f"taichi-sph: error: {exc}", file=sys.stderr)
        return 2
    from .headless import format_report, run_headless
    print(f"taichi-sph run: {scene.name}, Re = {scene.reynolds:g}, dp = {scene.dp:g} m, "
          f"t_end = {scene.t_end:g} s, arch = {arch}", file=sys.stderr, flush=True)
    try:
        summary = run_headless(scene, args.out, arch)
    except RuntimeError as exc:   # capacity exceeded and similar: say what happened, in one line
        print(f"taichi-sph: error: {exc}", file=sys.stderr)
        return 3
    print(format_report(summary))
    if args.out is not None:
        print(f"wrote {args.out / 'summary.json'} and {args.out / 'forces.csv'}")
    return 0 if summary["status"] == "ok" else 3


if __name__ == "__main__":
    sys.exit(main())
