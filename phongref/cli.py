"""The ``phongref`` command line.

Exit codes: 0 success, 1 a comparison failed, 2 a usage or input error
(reported as one line on stderr, never a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from phongref.errors import PhongrefError, SceneError
from phongref.outputs import file_output, folder_output, refuse_overwriting_inputs, scene_inputs
from phongref.text import printable

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

#: Display encodings of PNG output (as :data:`phongref.image.ENCODINGS`, which
#: would import colour-science just to build the parser).
ENCODINGS = ("srgb", "linear")


class _Lazy:
    """A module imported on first use.

    The console script imports this module before :func:`main` can catch
    anything: importing numpy, rich or colour-science here would make a
    Ctrl-C during start-up a traceback, and every command slower to start.
    """

    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str) -> Any:
        return getattr(importlib.import_module(self._name), attr)


def _lazy_function(module: str, name: str) -> Callable[..., Any]:
    def call(*args: Any, **kwargs: Any) -> Any:
        return getattr(importlib.import_module(module), name)(*args, **kwargs)

    call.__name__ = call.__qualname__ = name
    return call


np = _Lazy("numpy")
setups = _Lazy("phongref.setups")
write_exr = _lazy_function("phongref.image", "write_exr")
write_image = _lazy_function("phongref.image", "write_image")
write_png = _lazy_function("phongref.image", "write_png")
progress_bar = _lazy_function("phongref.progress", "progress_bar")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_USAGE, f"{self.prog}: error: {printable(message)}\n")


#: The flag that sets each render setting.
_FLAGS = {"width": "--width", "height": "--height", "spp": "--spp"}


def _with_flags(scene, flags: dict[str, str] | None = None, **overrides: int | None):
    """``scene.with_render(**overrides)``, a bad value blamed on the flag that gave it.

    ``flags`` maps a render setting to its flag where it is not ``--<name>``
    (``phongref gallery --size`` sets width and height).
    """
    try:
        return scene.with_render(**overrides)
    except SceneError as exc:
        key = exc.key.removeprefix("render.")
        if overrides.get(key) is None:
            raise
        raise PhongrefError(f"{(flags or _FLAGS).get(key, _FLAGS.get(key, key))}: {exc.problem}") from None


def _render_scene(scene, renderer: str, interpolation: str = "perspective", progress=None):
    if renderer in ("native", "raster"):
        from phongref.native import render

        return render(scene, progress=progress, raster=interpolation if renderer == "raster" else None)
    from phongref.mitsuba import render_mitsuba

    return render_mitsuba(scene)


def cmd_list(args: argparse.Namespace) -> int:
    width = max(map(len, setups.names()))
    for name in setups.names():
        print(f"{name:<{width}}  {printable(setups.load(name).description)}")
    return EXIT_OK


def cmd_render(args: argparse.Namespace) -> int:
    overrides = dict(width=args.width, height=args.height, spp=args.spp)
    if args.terms:
        if args.interpolation is not None and args.renderer != "raster":
            raise PhongrefError(f"--interpolation: applies to --renderer raster only, not {args.renderer}")
        args.interpolation = args.interpolation or "perspective"
        return _render_terms(args, overrides)
    if args.encoding is not None and not args.all and Path(args.output).suffix.lower() == ".exr":
        raise PhongrefError(f"--encoding: applies to PNG output only; {args.output} is an EXR "
                            "(linear float32, never encoded)")
    encoding = args.encoding or "srgb"
    if args.interpolation is not None and args.renderer != "raster":
        raise PhongrefError(f"--interpolation: applies to --renderer raster only, not {args.renderer}")
    args.interpolation = args.interpolation or "perspective"
    if args.all:
        if args.scene:
            raise PhongrefError("give either a setup/scene or --all, not both")
        out = folder_output("-o", args.output)
        if out.suffix:
            raise PhongrefError(f"{out}: with --all, -o names a directory")
        names = setups.names()
        scenes = [_with_flags(setups.load(name), **overrides) for name in names]
        refuse_overwriting_inputs("-o", [out / f"{n}{ext}" for n in names for ext in (".exr", ".png")],
                                  scene_inputs(*scenes))
        with progress_bar("rendering", len(names)) as advance:
            for name, scene in zip(names, scenes, strict=True):
                image = _render_scene(scene, args.renderer, args.interpolation)
                write_exr(out / f"{name}.exr", image)
                write_png(out / f"{name}.png", image, encoding)
                advance(name)
        print(f"wrote {2 * len(names)} images to {printable(out)}/")
        return EXIT_OK
    if not args.scene:
        raise PhongrefError("name a setup or a scene file, or use --all (see 'phongref list')")
    out = file_output("-o", args.output)
    if Path(args.output).suffix.lower() not in (".png", ".exr"):  # fail before rendering
        raise PhongrefError(f"{args.output}: unsupported image type; use .png or .exr")
    name, scene = setups.resolve(args.scene)
    scene = _with_flags(scene, **overrides)
    refuse_overwriting_inputs("-o", [args.output], scene.input_files())
    if args.renderer in ("native", "raster"):
        with progress_bar(f"rendering {name}", scene.render.height) as advance:
            done = [0]

            def rows_done(rows: int, total: int) -> None:
                advance("", rows - done[0])
                done[0] = rows

            image = _render_scene(scene, args.renderer, args.interpolation, rows_done)
    else:
        image = _render_scene(scene, args.renderer)
    write_image(out, image, encoding)
    print(f"wrote {printable(args.output)}")
    return EXIT_OK


def _render_terms(args: argparse.Namespace, overrides: dict) -> int:
    """``render SCENE --terms -o DIR/``: the render and each term of the model as its own image."""
    from phongref import terms_output

    if args.all:
        raise PhongrefError("--terms: renders one setup or scene into -o DIR; not with --all")
    if not args.scene:
        raise PhongrefError("--terms: name a setup or a scene file (see 'phongref list')")
    from phongref.native.terms import term_names

    terms_output.check_terms_folder(args.output, [])  # before the scene is read: fail fast
    name, scene = setups.resolve(args.scene)
    scene = _with_flags(scene, **overrides)
    out = terms_output.check_terms_folder(args.output, term_names(scene))  # before rendering
    refuse_overwriting_inputs("-o", out.outputs, scene.input_files())
    summary = {"scene": name, "renderer": args.renderer, "spp": scene.render.spp}
    if args.renderer == "mitsuba":
        from phongref.mitsuba.render import render_mitsuba_terms, set_variant

        summary["variant"] = set_variant()
        image, terms = render_mitsuba_terms(scene, summary["variant"])
    else:
        from phongref.native import render, render_terms

        raster = args.interpolation if args.renderer == "raster" else None
        if raster:
            summary["interpolation"] = raster
        with progress_bar(f"rendering {name}", 2) as advance:
            terms = render_terms(scene, raster=raster)  # first: it checks the memory of both
            advance("terms")
            image = render(scene, raster=raster)
            advance("render")
    sum_error = terms_output.write_terms_folder(out, image, terms, summary, args.encoding or "srgb")
    print("\n".join(terms_output.describe(terms)))
    shown = printable(args.output.rstrip("/") or args.output)
    print(f"wrote the render and {len(terms)} terms to {shown}/ (.exr and .png, "
          f"{terms_output.SUMMARY}); their linear values sum to the render within {sum_error:.1e} of its "
          "maximum")
    return EXIT_OK


def cmd_doctor(args: argparse.Namespace) -> int:
    from phongref.mitsuba.doctor import report

    print("\n".join(printable(line) for line in report().splitlines()))
    return EXIT_OK


def _check_names(names: list[str]) -> list[str]:
    for name in names:
        setups.path(name)  # raises a SceneError for an unknown name
    return names or setups.names()


def cmd_references(args: argparse.Namespace) -> int:
    from phongref import references

    names = _check_names(args.names)
    if args.update:  # before any render: where the references go, and that no setup's file is there
        root = references.update_root()
        refuse_overwriting_inputs(references.ENV_DIR if os.environ.get(references.ENV_DIR) else "--update",
                                  [], scene_inputs(*map(setups.load, names)),
                                  folders=[root / "scenes", root / "images"])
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
        print(f"{printable(st.name):<28} {state}")
    root = references.reference_dir()
    if args.update:
        print(f"{stale} of {len(statuses)} references rewritten under {printable(root)}/")
        return EXIT_OK
    if stale:
        print(f"{stale} of {len(statuses)} references out of date; run 'phongref references --update'")
        return EXIT_FAIL
    return EXIT_OK


def _fmt_row(c) -> str:
    m = c.metrics
    verdict = "PASS" if c.passed else "FAIL"
    flips = "-" if c.flips is None else str(c.flips.count)
    # Flips are ties of rounding (excused, however many) or unexplained (each one fails).
    split = "" if c.flips is None or not c.flips.count else \
        f"  ({c.flips.ties} tie{'' if c.flips.ties == 1 else 's'}, {c.flips.unexplained} unexplained)"
    return (f"{printable(c.name):<28} {m.ssim:>8.6f} {m.psnr:>8.1f} {m.max_rel:>10.2e} "
            f"{m.delta_e_mean:>9.2e} {m.flip_mean:>9.2e} {flips:>6}  {verdict}{split}")


def _against(item: str, against: str | None, resized: bool) -> str:
    """What a compared item is measured against: the flag, or the stored reference where one fits."""
    if against == "povray":
        return "povray"
    if against == "reference":
        if not setups.is_setup(item):
            raise PhongrefError(f"{item}: a scene file has no stored reference; use --against mitsuba")
        if resized:
            raise PhongrefError("--width/--height/--spp: the stored references are at each setup's own "
                                "size; use --against mitsuba to compare at another size")
        return "reference"
    if against == "mitsuba" or resized or not setups.is_setup(item):
        return "mitsuba"
    return "reference"


def _povray_plan(items: list[str], plan: list, named: bool) -> tuple[list[str], list, list[tuple[str, str]]]:
    """``--against povray``: POV-Ray must be installed; a scene it cannot render exactly is an error
    where it was named, and skipped with its reason where every setup is compared."""
    from phongref.povray import check_exportable, refusals, require_povray

    try:
        require_povray()
    except PhongrefError as exc:
        raise PhongrefError(f"{exc}: cannot compare against POV-Ray here (nothing was compared)") from None
    kept_items, kept, skipped = [], [], []
    for item, entry in zip(items, plan, strict=True):
        found = refusals(entry[1])
        if found and named:
            check_exportable(entry[1])  # one line naming the file, the key and why
        if found:
            skipped.append((entry[0], f"{found[0].key}: {found[0].reason}"))
        else:
            kept_items.append(item)
            kept.append(entry)
    return kept_items, kept, skipped


def cmd_compare(args: argparse.Namespace) -> int:
    import json

    from phongref.compare import MIN_SIDE, compare_setup

    overrides = dict(width=args.width, height=args.height, spp=args.spp)
    resized = any(v is not None for v in overrides.values())
    items = args.names or setups.names()
    plan = []
    for item, (name, scene) in zip(items, setups.resolve_all(items), strict=True):
        scene = _with_flags(scene, **overrides)
        r = scene.render
        if resized and min(r.width, r.height) < MIN_SIDE:
            raise PhongrefError(f"--width/--height: a comparison needs at least {MIN_SIDE}x{MIN_SIDE} "
                                f"pixels (SSIM's smallest window), got {r.width}x{r.height}")
        plan.append((name, scene, _against(item, args.against, resized)))
    skipped: list[tuple[str, str]] = []
    if args.against == "povray":
        items, plan, skipped = _povray_plan(items, plan, named=bool(args.names))
    results = []
    with progress_bar("comparing", len(plan)) as advance:
        for item, (name, scene, against) in zip(items, plan, strict=True):
            # A stored reference (and a setup's threshold overrides) go by the setup's own
            # name; the row keeps its unique one ("phong-2" for a setup given twice).
            c = compare_setup(item if against == "reference" else name, against=against, scene=scene)
            c.name = name
            results.append(c)
            advance(name)
    variant = None
    if any(against == "mitsuba" for _, _, against in plan):
        from phongref.mitsuba.variant import choose_variant

        variant = choose_variant().name
    passed = all(c.passed for c in results)
    if args.json:
        kinds = sorted({c.against for c in results})
        payload = {"against": kinds[0] if len(kinds) == 1 else "mixed", "mitsuba_variant": variant,
                   "passed": passed, "results": [c.as_dict() for c in results]}
        if args.against == "povray":
            payload |= {"against": "povray", "skipped": [{"name": n, "reason": why} for n, why in skipped]}
        print(json.dumps(_json_safe(payload), indent=2))
    else:
        print(f"{'setup':<28} {'SSIM':>8} {'PSNR dB':>8} {'max err':>10} {'ΔE2000':>9} {'FLIP':>9} "
              f"{'flips':>6}  verdict")
        for c in results:
            print(_fmt_row(c))
            for check in c.failures:
                print(f"    {check.describe()}")
        for n, why in skipped:
            print(f"{printable(n):<28} skipped: POV-Ray cannot render it exactly ({printable(why)})")
        n_fail = sum(not c.passed for c in results)
        kinds = sorted({c.against for c in results}) or [args.against]
        print(f"{len(results) - n_fail} passed, {n_fail} failed (against {' and '.join(kinds)}"
              + (f", Mitsuba {variant}" if variant else "")
              + (f", {len(skipped)} skipped" if skipped else "") + ")")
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

    scenes = [scene for _, scene in setups.resolve_all(args.names)]
    _check_page_folder("-o", args.output, "report", scene_inputs(*scenes))
    page, passed = build_report(args.output, args.names, galleries=not args.no_gallery,
                                problems_page=not args.no_gallery)
    print(f"wrote {printable(page)}" + ("" if passed else " (some comparisons FAIL: see the report)"))
    return EXIT_OK if passed else EXIT_FAIL


def _check_page_folder(flag: str, out_dir: str, kind: str, inputs: dict[str, str]) -> None:
    """Before any work: the page folder ``flag`` names may take a ``kind`` page, and nothing publishing
    there replaces or removes (the page, its marker, earlier run folders) is an input."""
    from phongref.report.publish import check_folder, owned_paths

    folder_output(flag, out_dir)
    check_folder(out_dir, kind=kind)
    files, runs = owned_paths(out_dir)
    refuse_overwriting_inputs(flag, files, inputs, folders=runs)


def cmd_gallery(args: argparse.Namespace) -> int:
    from phongref.report import write_gallery
    from phongref.scene import Scene

    if args.size < 8:
        raise PhongrefError(f"--size must be at least 8 pixels, got {args.size}")
    # Checked here, so that a bad value is blamed on its flag, not on a sphere's scene.
    _with_flags(Scene(), {"width": "--size", "height": "--size"}, width=args.size, height=args.size,
                spp=args.spp)
    page, passed = write_gallery(args.which, args.output, args.encoding, args.size, args.spp)
    print(f"wrote {printable(page)}" + ("" if passed else " (some spheres FAIL: see the page)"))
    return EXIT_OK if passed else EXIT_FAIL


#: The demos of ``phongref problems`` (phongref.report.problems.DEMOS, named here so that building
#: the parser imports nothing heavy).
PROBLEM_DEMOS = ("mach_bands", "highlights", "silhouette", "perspective", "orientation", "t_junction",
                 "vertex_normals")


def cmd_problems(args: argparse.Namespace) -> int:
    from phongref.report import write_problems
    from phongref.report.problems import DEMOS

    unknown = [d for d in args.demos if d not in DEMOS]
    if unknown:
        raise PhongrefError(f"unknown demo {printable(unknown[0])!r}; choose from {', '.join(DEMOS)}")
    demos = list(dict.fromkeys(args.demos))  # each once, in the order given
    page, passed = write_problems(args.output, demos or None)
    print(f"wrote {printable(page)}" + ("" if passed else " (a check FAILS: see the page)"))
    return EXIT_OK if passed else EXIT_FAIL


def cmd_check(args: argparse.Namespace) -> int:
    """``phongref check IMAGE --against SETUP``: exit 0 when the image matches, 1 when not."""
    import json

    from phongref.compare.check import check_image, format_text, write_report

    if args.report is not None:
        inputs = {args.image: "the image to check", **setups.resolve(args.against)[1].input_files()}
        _check_page_folder("--report", args.report, "check", inputs)
    result = check_image(args.image, args.against)
    page = write_report(result, args.report) if args.report else None
    if args.json:
        payload = result.as_dict() | {"report": str(page) if page else None}
        print(json.dumps(_json_safe(payload), indent=2))
    else:
        print("\n".join(printable(line) for line in format_text(result).split("\n")))
        if page:
            print(f"wrote {printable(page)}")
    return EXIT_OK if result.passed else EXIT_FAIL


def cmd_sweep(args: argparse.Namespace) -> int:
    """``phongref sweep SCENE --param KEY=VALUES … -o DIR``: the grid of cells, on Dask, as a page."""
    import shlex

    from phongref.sweep import plan_sweep, run_sweep
    from phongref.sweep.execute import choose_scheduler

    # --scheduler, else --workers (0: no cluster), else $DASK_SCHEDULER_ADDRESS, else a local cluster.
    scheduler, via = choose_scheduler(args.scheduler, args.workers)
    # Everything is checked (every cell's scene parsed) before a cluster starts.
    plan = plan_sweep(args.scene, args.param, args.output, args.renderer, args.metric, args.encoding)
    command = shlex.join(["phongref", "sweep", args.scene, *(f"--param={p}" for p in args.param),
                          "--renderer", args.renderer, "-o", args.output])
    executor = "local" if args.workers == 0 else "dask"
    result = run_sweep(plan, executor, scheduler=scheduler, workers=args.workers or None, command=command,
                       via=via or None)
    if result.skipped < len(plan.tasks):
        rate = (len(plan.tasks) - result.skipped) / result.seconds
        failed = f", {len(result.failed)} failed" if result.failed else ""
        print(f"{len(plan.tasks)} cells: {result.rendered} rendered by {result.where} in "
              f"{result.seconds:.1f} s ({rate:.2f} cells/s){failed}, {result.skipped} already in "
              f"{printable(str(plan.out))}/")
    else:
        print(f"{len(plan.tasks)} cells: all already in {printable(str(plan.out))}/, nothing rendered")
    for r in result.failed:
        print(f"cell {printable(r['label'])}: {printable(r.get('error', ''))}", file=sys.stderr)
    for r in result.comparisons_failed:
        why = "; ".join(r.get("failures", []))
        print(f"cell {printable(r['label'])}: comparison FAILS: {printable(why)}")
    n_failed = len(result.failed)
    print(f"wrote {printable(str(result.page))}"
          + (f" ({n_failed} cell{'s' if n_failed > 1 else ''} failed)" if n_failed else ""))
    return EXIT_FAIL if result.failed or result.comparisons_failed else EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    """``phongref export SCENE --povray -o scene.pov``: the scene for POV-Ray, exactly or refused."""
    from phongref.povray import write_pov

    target = file_output("-o", args.output)
    if Path(args.output).suffix.lower() != ".pov":
        raise PhongrefError(f"-o {printable(args.output)}: a POV-Ray scene is written as .pov")
    name, scene = setups.resolve(args.scene)
    refuse_overwriting_inputs("-o", [args.output], scene.input_files())
    write_pov(scene, target)
    out = Path(args.output)
    r = scene.render
    k = r.strata
    print(f"wrote {printable(out)}")
    print(f"render it with: povray +I{printable(out.name)} +O{printable(out.stem)}.exr +FE File_Gamma=1.0 -A "
          f"+W{r.width * k} +H{r.height * k}"
          + (f"  (then the mean of each {k}x{k} block: {r.spp} spp)" if k > 1 else ""))
    return EXIT_OK


def cmd_show(args: argparse.Namespace) -> int:
    """Print a built-in setup's TOML file as it stands (to render it elsewhere).

    A mesh, texture, height or normal-map file named relative to the setup is printed as an
    absolute path, so the TOML works wherever it is saved (on this machine).
    """
    import json
    import re

    path = setups.path(args.name)
    text = path.read_text(encoding="utf-8")

    def absolute(m: re.Match) -> str:
        name = json.loads(m.group(2))
        return m.group(1) + json.dumps(str((path.parent / name).resolve()), ensure_ascii=False)

    print(re.sub(r'\b((?:file|bitmap|normal_map)\s*=\s*)("(?:[^"\\]|\\.)*")', absolute, text), end="")
    return EXIT_OK


def _bake_mesh(spec: str):
    """A mesh for ``phongref bake``: an OBJ/PLY file, or ``SCENE#N`` (object N of a setup or scene file)."""
    from phongref.scene import MeshObject, meshes

    if "#" in spec:
        where, _, index = spec.rpartition("#")
        name, scene = setups.resolve(where)
        try:
            if not index.isdigit():  # "-1" is not an object number here
                raise ValueError(index)
            obj = scene.objects[int(index)]
        except (ValueError, IndexError):
            raise PhongrefError(f"{spec}: {name} has objects 0..{len(scene.objects) - 1}; "
                                f"got {index!r}") from None
        if not isinstance(obj, MeshObject):
            raise PhongrefError(f"{spec}: object {index} of {name} is a {obj.type}, not a mesh")
        return obj
    if setups.is_setup(spec) or Path(spec).suffix.lower() == ".toml":  # a scene, not a mesh file
        _, scene = setups.resolve(spec)
        what = "a setup" if setups.is_setup(spec) else "a scene file"
        found = [i for i, o in enumerate(scene.objects) if isinstance(o, MeshObject)]
        if not found:
            raise PhongrefError(f"{spec}: {what} with no mesh object, not a mesh file; give an OBJ/PLY file")
        raise PhongrefError(f"{spec}: {what}, not a mesh file; name its mesh object: {spec}#{found[0]}"
                            + (f" (mesh objects: {', '.join(map(str, found))})" if len(found) > 1 else ""))
    try:
        return meshes.load_mesh(spec)
    except meshes.MeshError as exc:
        raise PhongrefError(str(exc)) from None


def _bake_inputs(spec: str, which: str) -> dict[str, str]:
    """The files ``phongref bake`` reads for HIGH or LOW: the mesh file, or the scene of ``SCENE#N``."""
    if "#" in spec:
        return setups.resolve(spec.rpartition("#")[0])[1].input_files()
    return {spec: f"the {which} mesh"}


def cmd_bake(args: argparse.Namespace) -> int:
    """``phongref bake HIGH LOW -o normal.png``: a tangent-space normal map of HIGH in LOW's uvs."""
    import time

    from phongref.native.bake import bake_normal_map, write_normal_map

    out = file_output("-o", args.output)
    if Path(args.output).suffix.lower() not in (".png", ".exr"):
        raise PhongrefError(f"-o {printable(args.output)}: a normal map is written as .png (8-bit, raw) "
                            "or .exr (float)")
    high, low = _bake_mesh(args.high), _bake_mesh(args.low)
    inputs = _bake_inputs(args.high, "HIGH") | _bake_inputs(args.low, "LOW")
    refuse_overwriting_inputs("-o", [args.output], inputs)
    start = time.perf_counter()
    result = bake_normal_map(high, low, args.size, args.cage, args.max_distance,
                             names=(args.high, args.low))
    write_normal_map(out, result)
    print(f"baked {len(high.faces)} triangles onto {len(low.faces)}: {result.summary()} "
          f"in {time.perf_counter() - start:.2f} s")
    print(f"wrote {printable(args.output)}")
    return EXIT_OK


def cmd_raytree(args: argparse.Namespace) -> int:
    """``phongref raytree SCENE --pixel X Y``: the ray tree of one pixel's centre sample."""
    from phongref.native.raytree import format_tree, ray_tree

    out = file_output("-o", args.output) if args.output is not None else None
    if args.output is not None and Path(args.output).suffix.lower() not in (".svg", ".png"):
        raise PhongrefError(f"-o {printable(args.output)}: the tree is drawn as .svg or .png")
    name, scene = setups.resolve(args.scene)
    scene = _with_flags(scene, width=args.width, height=args.height)
    if out is not None:
        refuse_overwriting_inputs("-o", [args.output], scene.input_files())
    x, y = args.pixel
    tree = ray_tree(scene, x, y)
    total = tree.total()
    r = scene.render
    depth = f", max_depth {r.max_depth}" if r.integrator == "whitted" else ""
    print(f"{printable(name)}: pixel ({x}, {y}) of {r.width}x{r.height}, centre sample, "
          f"{r.integrator} integrator{depth}")
    print("\n".join(printable(line) for line in format_tree(tree).split("\n")))
    print(f"sum of the contributions: {total[0]:.6g} {total[1]:.6g} {total[2]:.6g}")
    if out is not None:
        from phongref.native.raytree import draw_tree

        draw_tree(tree, out, f"{name}: the ray tree of pixel ({x}, {y})")
        print(f"wrote {printable(args.output)}")
    return EXIT_OK


def _map_size(text: str) -> int | tuple[int, int]:
    """``N`` (square) or ``WxH`` texels, each in 1..8192."""
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"N or WxH texels, got {text!r}") from None
    if len(values) not in (1, 2) or not all(1 <= v <= 8192 for v in values):
        raise argparse.ArgumentTypeError(f"N or WxH, each in 1..8192, got {text!r}")
    return values[0] if len(values) == 1 else (values[0], values[1])


def _distance(text: str) -> float:
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a distance, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite distance >= 0, got {text!r}")
    return value


def _cage(text: str) -> float:
    """``--cage``: a distance > 0 (a ray that starts on the low-poly surface cannot see it)."""
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a distance, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite distance > 0, got {text!r}")
    return value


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
    p.add_argument("--encoding", choices=ENCODINGS, default=None,
                   help="PNG encoding: sRGB (default) or the clamped linear values (PNG only)")
    p.add_argument("--renderer", choices=("native", "raster", "mitsuba"), default="native",
                   help="native: the numpy ray caster (default); raster: the same, with meshes "
                        "scan-converted by the scanline rasterizer; mitsuba: Mitsuba 3")
    p.add_argument("--interpolation", choices=("perspective", "screen"), default=None,
                   help="the rasterizer's interpolation (with --renderer raster): perspective-correct "
                        "(default, equal to the ray caster) or screen-space, as the classic scanline "
                        "algorithm interpolates")
    p.add_argument("--terms", action="store_true",
                   help="also split the render into the terms of the model, one image each (emission, "
                        "ambient, each light's diffuse and specular, depth cueing's fog, Whitted's "
                        "reflected and transmitted rays, the background): -o names a directory")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("compare", help="compare native renders with Mitsuba (exit 1 on a failure)")
    p.add_argument("names", nargs="*", help="setups and scene files (default: every setup)")
    p.add_argument("--against", choices=("reference", "mitsuba", "povray"), default=None,
                   help="the stored reference images, a fresh Mitsuba render compared sample by "
                        "sample with labels, or POV-Ray's render of the exported scene compared sample "
                        "by sample within half-float rounding (setups POV-Ray cannot render exactly are "
                        "skipped unless named) (default: the reference for a setup at its own size, "
                        "else Mitsuba)")
    p.add_argument("--width", type=int)
    p.add_argument("--height", type=int)
    p.add_argument("--spp", type=int, help="samples per pixel, a perfect square")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("report", help="the main job: both renderers, every setup, an HTML report")
    p.add_argument("-o", "--output", default="reports", help="report folder (default: reports/)")
    p.add_argument("names", nargs="*", help="setups and scene files (default: every setup)")
    p.add_argument("--no-gallery", action="store_true",
                   help="skip the sphere galleries and the problems-of-interpolated-shading page")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("gallery", help="render Foley's Kd / Ka / specular sphere figures, the shading "
                       "modes (flat, Gouraud, Phong) and the normal-map baking demo with both renderers")
    p.add_argument("which", nargs="?", default="all",
                   choices=("kd", "ka", "specular", "shading", "baking", "whitted", "all"))
    p.add_argument("-o", "--output", default="reports/gallery", help="folder (default: reports/gallery/)")
    p.add_argument("--encoding", choices=ENCODINGS, default="linear",
                   help="display encoding (default: linear, as Foley's figures)")
    p.add_argument("--size", type=int, default=128, help="pixels per sphere image (default 128)")
    p.add_argument("--spp", type=int, default=4, help="samples per pixel, a perfect square (default 4)")
    p.set_defaults(func=cmd_gallery)

    p = sub.add_parser("problems", help="the problems of interpolated shading (Mach bands, lost highlights, "
                       "silhouettes, perspective, orientation, T-junctions, vertex normals), rendered and "
                       "measured")
    p.add_argument("demos", nargs="*", metavar="DEMO",
                   help=f"which demos (default: all): {', '.join(PROBLEM_DEMOS)}")
    p.add_argument("-o", "--output", default="reports/problems", help="folder (default: reports/problems/)")
    p.set_defaults(func=cmd_problems)

    p = sub.add_parser("doctor", help="show the Mitsuba variant in use and why")
    p.set_defaults(func=cmd_doctor)

    p = sub.add_parser("references", help="check (or --update) the stored Mitsuba references")
    p.add_argument("names", nargs="*", help="setups (default: all)")
    p.add_argument("--update", action="store_true", help="rewrite references that are new or differ")
    p.set_defaults(func=cmd_references)

    p = sub.add_parser("check", help="check another renderer's image against a setup "
                                     "(exit 1 when it does not match)")
    p.add_argument("image", help="the image to check: .exr (linear) or .png (sRGB, 8 or 16 bits)")
    p.add_argument("--against", required=True, metavar="SETUP_OR_FILE",
                   help="built-in setup name or path to a TOML scene")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--report", metavar="DIR", help="also write an HTML page to DIR/index.html")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("bake", help="bake a tangent-space normal map of a high-poly mesh into a low-poly "
                                    "mesh's uvs",
                       description="For each texel of LOW's uv layout, cast a ray from LOW's surface moved "
                                   "out by the cage distance, inwards along its normal, against HIGH; store "
                                   "HIGH's normal in LOW's tangent frame (Mitsuba 3.9.1's: per-face dp_du) "
                                   "as a raw PNG, RGB = (n + 1)/2. HIGH and LOW are OBJ/PLY files, or "
                                   "SCENE#N: object N of a setup or scene file, in its world space.")
    p.add_argument("high", metavar="HIGH", help="the detailed mesh (file, or SCENE#N)")
    p.add_argument("low", metavar="LOW", help="the mesh the map is for; needs uvs (file, or SCENE#N)")
    p.add_argument("-o", "--output", required=True,
                   help="the normal map to write: .png (8-bit raw codes) or .exr (float32)")
    p.add_argument("--size", type=_map_size, default=1024,
                   help="texels: N (square) or WxH (default 1024)")
    p.add_argument("--cage", type=_cage, default=None,
                   help="how far out along LOW's normal each ray starts (default: 2%% of LOW's "
                        "bounding-box diagonal)")
    p.add_argument("--max-distance", type=_distance, default=None,
                   help="how far inside the cage a hit may lie (default: twice the cage)")
    p.set_defaults(func=cmd_bake)

    p = sub.add_parser("raytree", help="print the ray tree of one pixel (Whitted ray tracing): every ray, "
                                       "what it hit, what it carried and gave")
    p.add_argument("scene", help="built-in setup name or path to a TOML scene")
    p.add_argument("--pixel", nargs=2, type=int, required=True, metavar=("X", "Y"),
                   help="column and row (from the top left) of the pixel")
    p.add_argument("-o", "--output", help="also draw the tree: .svg or .png")
    p.add_argument("--width", type=int)
    p.add_argument("--height", type=int)
    p.set_defaults(func=cmd_raytree)

    p = sub.add_parser("sweep", help="render a scene over a grid of parameter values (on Dask) as a gallery "
                                     "page with a heat map",
                       description="Sweep numeric keys of a scene over the full grid of their "
                                   "values. Each cell is one task on a Dask cluster (a local one of worker "
                                   "processes by default), written into DIR/cells/ whole or not at all; a "
                                   "rerun renders only the cells not yet there. Exit 1 if a cell fails (or, "
                                   "with --renderer both, a comparison fails).")
    p.add_argument("scene", help="built-in setup name or path to a TOML scene")
    p.add_argument("--param", action="append", required=True, metavar="KEY=VALUES",
                   help="a numeric key by its dotted TOML path (materials.m.kd, lights[0].intensity, "
                        "materials.m.Od[1]; a scalar for a whole array sets every component) and its values: "
                        "START:STOP:COUNT (inclusive) or a comma list; repeat for more dimensions (the "
                        "first along the columns, the second along the rows, further ones as more grids)")
    p.add_argument("--renderer", choices=("native", "mitsuba", "both"), default="native",
                   help="native (default), mitsuba, or both, compared label-aware as 'phongref compare' does")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="the sweep's folder (DIR/index.html)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: "
                        "$DASK_SCHEDULER_ADDRESS, else a local cluster); its workers must share DIR's "
                        "file system")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: the cores); "
                                               "0: no cluster, the cells one after another in this process; "
                                               "N or 0 wins over $DASK_SCHEDULER_ADDRESS")
    p.add_argument("--metric", help="what the heat map shows (default: mean_luminance, or max_rel with "
                                    "--renderer both)")
    p.add_argument("--encoding", choices=ENCODINGS, default="srgb", help="the cells' PNGs (default: srgb)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("export", help="write a setup or scene file for another renderer (POV-Ray 3.7), "
                                      "exactly or not at all",
                       description="Write SCENE as a POV-Ray 3.7 scene file that renders the same values "
                                   "(up to rounding). A scene POV-Ray cannot express exactly (depth cueing, "
                                   "Gouraud shading, bitmaps, ...) is refused with one line naming the key "
                                   "and why (docs/design.md, \"POV-Ray\").")
    p.add_argument("scene", help="built-in setup name or path to a TOML scene")
    p.add_argument("--povray", action="store_true", required=True,
                   help="POV-Ray 3.7 scene description language (the only format so far)")
    p.add_argument("-o", "--output", required=True, help="the .pov file to write")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("show", help="print a built-in setup's TOML (e.g. to render it in another renderer)")
    p.add_argument("name", help="built-in setup name (see 'phongref list')")
    p.set_defaults(func=cmd_show)
    return parser


def _format_warning(message, category, filename, lineno, line=None) -> str:
    return f"phongref: warning: {printable(message)}\n"  # one plain line, not a source location


def _error(message: object) -> int:
    print(f"phongref: error: {printable(message)}", file=sys.stderr)
    return EXIT_USAGE


def _preload(args: argparse.Namespace) -> None:
    """Import what the command needs up front, with Ctrl-C held (see phongref.interrupts)."""
    from phongref import interrupts

    modules = list(interrupts.CORE_MODULES)
    if args.command not in ("list", "show", "doctor"):
        modules += interrupts.IMAGE_MODULES
    if args.command not in ("list", "show", "doctor", "render", "export"):
        modules += interrupts.COMPARE_MODULES
    interrupts.preload(modules)


def _run(argv: Sequence[str] | None) -> int:
    """Parse and run one command; user errors become one line and exit 2."""
    args = build_parser().parse_args(argv)
    try:
        _preload(args)
        return int(args.func(args))
    except PhongrefError as exc:
        return _error(exc)
    except BrokenPipeError:
        raise  # an OSError, but not an error: main() ends quietly
    except OSError as exc:  # e.g. an output folder that cannot be written
        where = f"{exc.filename}: " if exc.filename else ""
        return _error(f"{where}{exc.strerror or exc}")
    except MemoryError:
        return _error("out of memory (try a smaller --width/--height or --spp)")


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's last flush cannot fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout has no file descriptor (tests)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """The ``phongref`` command: exit 0, 1 (a comparison failed), 2 (usage) or 130 (Ctrl-C).

    Ctrl-C at any point, imports included, ends with one line; a closed
    stdout pipe (``phongref list | head -1``) ends quietly with exit 0.
    """
    try:
        warnings.formatwarning = _format_warning
        try:
            return _run(argv)
        finally:
            sys.stdout.flush()  # a closed pipe shows here, where it is caught, not at exit
    except KeyboardInterrupt:
        print("phongref: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `phongref list | head -1`
        _silence_stdout()
        return EXIT_OK


def entry() -> None:
    """The console script: :func:`main`, then exit with its code.

    Once main has returned, the work is done and reported: a Ctrl-C during
    the interpreter's shutdown (joining render threads, flushing files) is
    ignored rather than killing the process with SIGINT.
    """
    import signal

    code = main()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
