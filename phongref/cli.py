"""The ``phongref`` command line.

Exit codes: 0 success, 1 a comparison failed, 2 a usage or input error
(reported as one line on stderr, never a traceback).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from phongref import setups
from phongref.errors import PhongrefError
from phongref.image import ENCODINGS, write_exr, write_image, write_png
from phongref.progress import progress_bar

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _render_scene(scene, renderer: str):
    if renderer == "native":
        from phongref.native import render

        return render(scene)
    from phongref.mitsuba import render_mitsuba

    return render_mitsuba(scene)


def cmd_list(args: argparse.Namespace) -> int:
    width = max(map(len, setups.names()))
    for name in setups.names():
        print(f"{name:<{width}}  {setups.load(name).description}")
    return EXIT_OK


def cmd_render(args: argparse.Namespace) -> int:
    overrides = dict(width=args.width, height=args.height, spp=args.spp)
    if args.all:
        if args.scene:
            raise PhongrefError("give either a setup/scene or --all, not both")
        out = Path(args.output)
        if out.suffix:
            raise PhongrefError(f"{out}: with --all, -o names a directory")
        names = setups.names()
        with progress_bar("rendering", len(names)) as advance:
            for name in names:
                scene = setups.load(name).with_render(**overrides)
                image = _render_scene(scene, args.renderer)
                write_exr(out / f"{name}.exr", image)
                write_png(out / f"{name}.png", image, args.encoding)
                advance(name)
        print(f"wrote {2 * len(names)} images to {out}/")
        return EXIT_OK
    if not args.scene:
        raise PhongrefError("name a setup or a scene file, or use --all (see 'phongref list')")
    if Path(args.output).suffix.lower() not in (".png", ".exr"):  # fail before rendering
        raise PhongrefError(f"{args.output}: unsupported image type; use .png or .exr")
    name, scene = setups.resolve(args.scene)
    scene = scene.with_render(**overrides)
    if args.renderer == "native":
        from phongref.native import render

        with progress_bar(f"rendering {name}", scene.render.height) as advance:
            done = [0]

            def rows_done(rows: int, total: int) -> None:
                advance("", rows - done[0])
                done[0] = rows

            image = render(scene, progress=rows_done)
    else:
        image = _render_scene(scene, args.renderer)
    write_image(args.output, image, args.encoding)
    print(f"wrote {args.output}")
    return EXIT_OK


def cmd_doctor(args: argparse.Namespace) -> int:
    from phongref.mitsuba.doctor import report

    print(report())
    return EXIT_OK


def _check_names(names: list[str]) -> list[str]:
    for name in names:
        setups.path(name)  # raises a SceneError for an unknown name
    return names or setups.names()


def cmd_references(args: argparse.Namespace) -> int:
    from phongref import references

    names = _check_names(args.names)
    action = references.update if args.update else references.check
    stale = 0
    with progress_bar("references", len(names)) as advance:
        statuses = []
        for name in names:
            statuses.extend(action([name]))
            advance(name)
    for st in statuses:
        if st.ok:
            state = "up to date"
        else:
            stale += 1
            parts = [f"scene {st.scene}"] if st.scene != "ok" else []
            if st.image != "ok":
                parts.append(f"image {st.image}" + (f" (max rel. error {st.image_error:.2e})"
                                                   if np.isfinite(st.image_error) else ""))
            state = ("rewrote: " if args.update else "OUT OF DATE: ") + ", ".join(parts)
        print(f"{st.name:<28} {state}")
    root = references.reference_dir()
    if args.update:
        print(f"{stale} of {len(statuses)} references rewritten under {root}/")
        return EXIT_OK
    if stale:
        print(f"{stale} of {len(statuses)} references out of date; run 'phongref references --update'")
        return EXIT_FAIL
    return EXIT_OK


def _fmt_row(c) -> str:
    m = c.metrics
    verdict = "PASS" if c.passed else "FAIL"
    return (f"{c.name:<28} {m.ssim:>8.6f} {m.psnr:>8.1f} {m.max_rel:>10.2e} {m.delta_e_mean:>9.2e} "
            f"{m.flip_mean:>9.2e}  {verdict}")


def cmd_compare(args: argparse.Namespace) -> int:
    import json

    from phongref.compare import compare_setup

    names = _check_names(args.names)
    results = []
    with progress_bar(f"comparing with {args.against}", len(names)) as advance:
        for name in names:
            results.append(compare_setup(name, against=args.against))
            advance(name)
    variant = None
    if args.against == "mitsuba":
        from phongref.mitsuba.variant import choose_variant

        variant = choose_variant().name
    passed = all(c.passed for c in results)
    if args.json:
        payload = {"against": args.against, "mitsuba_variant": variant, "passed": passed,
                   "results": [c.as_dict() for c in results]}
        print(json.dumps(_json_safe(payload), indent=2))
    else:
        print(f"{'setup':<28} {'SSIM':>8} {'PSNR dB':>8} {'max err':>10} {'ΔE2000':>9} {'FLIP':>9}  verdict")
        for c in results:
            print(_fmt_row(c))
            for check in c.failures:
                print(f"    {check.describe()}")
        n_fail = sum(not c.passed for c in results)
        print(f"{len(results) - n_fail} passed, {n_fail} failed (against {args.against}"
              + (f", Mitsuba {variant}" if variant else "") + ")")
    return EXIT_OK if passed else EXIT_FAIL


def _json_safe(value):
    """JSON has no infinity: write non-finite numbers as strings ("inf")."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value


def cmd_report(args: argparse.Namespace) -> int:
    from phongref.report import build_report

    names = _check_names(args.names)
    page, passed = build_report(args.output, names, galleries=not args.no_gallery)
    print(f"wrote {page}" + ("" if passed else " (some comparisons FAIL: see the report)"))
    return EXIT_OK if passed else EXIT_FAIL


def cmd_gallery(args: argparse.Namespace) -> int:
    from phongref.report import write_gallery

    if args.size < 8:
        raise PhongrefError(f"--size must be at least 8 pixels, got {args.size}")
    page, passed = write_gallery(args.which, args.output, args.encoding, args.size, args.spp)
    print(f"wrote {page}" + ("" if passed else " (some spheres FAIL: see the page)"))
    return EXIT_OK if passed else EXIT_FAIL


def build_parser() -> argparse.ArgumentParser:
    from phongref import __version__

    parser = _Parser(
        prog="phongref",
        description="Reference renders of the classic illumination and shading models: "
                    "a native numpy renderer next to Mitsuba 3, compared.",
        epilog="Exit codes: 0 success, 1 a comparison failed, 2 a usage or input error. "
               "Scene format: docs/scene-format.md.")
    parser.add_argument("--version", action="version", version=f"phongref {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("list", help="list the built-in setups")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("render", help="render a setup or scene file")
    p.add_argument("scene", nargs="?", help="built-in setup name or path to a TOML scene")
    p.add_argument("--all", action="store_true", help="render every built-in setup into -o DIR")
    p.add_argument("-o", "--output", required=True, help="output .png/.exr (or a directory with --all)")
    p.add_argument("--width", type=int)
    p.add_argument("--height", type=int)
    p.add_argument("--spp", type=int, help="samples per pixel, a perfect square")
    p.add_argument("--encoding", choices=ENCODINGS, default="srgb",
                   help="PNG encoding: sRGB (default) or the clamped linear values")
    p.add_argument("--renderer", choices=("native", "mitsuba"), default="native")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("compare", help="compare native renders with Mitsuba (exit 1 on a failure)")
    p.add_argument("names", nargs="*", help="setups (default: all)")
    p.add_argument("--against", choices=("reference", "mitsuba"), default="reference",
                   help="the stored reference images (default) or a fresh Mitsuba render")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("report", help="the main job: both renderers, every setup, an HTML report")
    p.add_argument("-o", "--output", default="reports", help="report folder (default: reports/)")
    p.add_argument("names", nargs="*", help="setups (default: all)")
    p.add_argument("--no-gallery", action="store_true", help="skip the sphere galleries")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("gallery", help="render Foley's Kd / Ka / specular sphere figures with both renderers")
    p.add_argument("which", nargs="?", default="all", choices=("kd", "ka", "specular", "all"))
    p.add_argument("-o", "--output", default="reports/gallery", help="folder (default: reports/gallery/)")
    p.add_argument("--encoding", choices=ENCODINGS, default="linear",
                   help="display encoding (default: linear, as Foley's figures)")
    p.add_argument("--size", type=int, default=128, help="pixels per sphere image (default 128)")
    p.add_argument("--spp", type=int, default=4, help="samples per pixel, a perfect square (default 4)")
    p.set_defaults(func=cmd_gallery)

    p = sub.add_parser("doctor", help="show the Mitsuba variant in use and why")
    p.set_defaults(func=cmd_doctor)

    p = sub.add_parser("references", help="check (or --update) the stored Mitsuba references")
    p.add_argument("names", nargs="*", help="setups (default: all)")
    p.add_argument("--update", action="store_true", help="rewrite references that are new or differ")
    p.set_defaults(func=cmd_references)
    return parser


def _format_warning(message, category, filename, lineno, line=None) -> str:
    return f"phongref: warning: {message}\n"  # one plain line, not a source location


def main(argv: Sequence[str] | None = None) -> int:
    warnings.formatwarning = _format_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except PhongrefError as exc:
        print(f"phongref: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # e.g. an output folder that cannot be written
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"phongref: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("phongref: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `phongref compare --json | head`
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
