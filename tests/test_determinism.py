"""Everything phongref writes to disk is the same bytes whatever BLAS kernel, libm or CPU features run it.

OpenBLAS picks its kernel by the CPU, and ``OPENBLAS_CORETYPE`` overrides
the choice (set on some machines because older OpenBLAS builds misbehave
there): a Haswell kernel fuses multiply-adds that a SkylakeX one rounds
apart. numpy dispatches its own loops by CPU feature (AVX-512 SVML for
power, exp, arctan2…), and ``NPY_DISABLE_CPU_FEATURES`` makes it take the
loops of an older CPU. glibc's libm picks FMA variants of sin, cos, tan,
atan, exp, log and pow at run time, and ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F``
(glibc >= 2.33 names; the older ``*_Usable`` ones are silently ignored)
makes it take the plain ones. numba compiles its kernels for the CPU it
runs on, and ``NUMBA_CPU_NAME=generic`` for a baseline x86-64. Each variant
below runs ``tests/fingerprint.py`` in a fresh interpreter and must give the
files of the run with nothing set; where the variant is meant to change
libm's or numpy's own results on this CPU, the fingerprint's probes must
show that it did, so that the equality proves something.
"""

from __future__ import annotations

import json
import os
import platform
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

SCRIPT = Path(__file__).with_name("fingerprint.py")
#: OpenBLAS kernels of x86-64 CPUs old and new (OpenBLAS's ``driver/others/dynamic.c`` names).
CORETYPES = ("Haswell", "Zen", "Prescott", "SkylakeX")


#: glibc's libm without its AVX2/FMA/AVX-512 variants (glibc >= 2.33 spells them so).
GLIBC_PLAIN = "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F"
#: What a variant sets; the test clears these from its own environment first.
KNOBS = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "GLIBC_TUNABLES", "NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")


def _numpy_dispatch() -> list[str]:
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def _has(feature: str) -> bool:
    from numpy._core._multiarray_umath import __cpu_features__

    return bool(__cpu_features__.get(feature))


def _variants() -> dict[str, tuple[dict[str, str], tuple[str, ...]]]:
    """Each variant's environment, and the probes it must change on this CPU."""
    variants: dict[str, tuple[dict[str, str], tuple[str, ...]]] = {
        f"OPENBLAS_CORETYPE={c}": ({"OPENBLAS_CORETYPE": c}, ()) for c in CORETYPES}
    found = _numpy_dispatch()
    # numpy's float64 power goes to SVML only with AVX512_SKX; glibc's FMA variants need FMA and AVX2.
    numpy_probe = ("numpy power",) if _has("AVX512_SKX") else ()
    libm_probe = ("libm sin",) if _has("FMA3") and _has("AVX2") and platform.libc_ver()[0] == "glibc" else ()
    if found:  # numpy's loops for the baseline CPU only (and an old BLAS kernel with them)
        variants["numpy baseline loops"] = ({"NPY_DISABLE_CPU_FEATURES": " ".join(found),
                                             "OPENBLAS_CORETYPE": "Prescott"}, numpy_probe)
    variants["glibc libm without FMA"] = ({"GLIBC_TUNABLES": GLIBC_PLAIN}, libm_probe)
    # An x86-64 without AVX2 or FMA throughout: numpy, libm, OpenBLAS and numba's code.
    old = {"GLIBC_TUNABLES": GLIBC_PLAIN, "OPENBLAS_CORETYPE": "Prescott", "NUMBA_CPU_NAME": "generic"}
    if found:
        old["NPY_DISABLE_CPU_FEATURES"] = " ".join(found)
    variants["baseline x86-64 (numpy, libm, OpenBLAS, numba)"] = (old, libm_probe + numpy_probe * bool(found))
    return variants


def _run(env_extra: dict[str, str], renders: bool) -> dict[str, dict[str, str]]:
    env = {k: v for k, v in os.environ.items() if k not in KNOBS}
    env.update(env_extra)
    args = [sys.executable, str(SCRIPT)] + (["--renders"] if renders else [])
    done = subprocess.run(args, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout)


def _all(renders: bool) -> tuple[dict[str, dict[str, str]], dict[str, dict[str, dict[str, str]]]]:
    variants = _variants()
    with ThreadPoolExecutor(2) as pool:
        base = pool.submit(_run, {}, renders)
        runs = {name: pool.submit(_run, env, renders) for name, (env, _) in variants.items()}
        return base.result(), {name: run.result() for name, run in runs.items()}


def _differences(base: dict[str, str], other: dict[str, str]) -> list[str]:
    return sorted(k for k in base.keys() | other.keys() if base.get(k) != other.get(k))


def _check(base: dict[str, dict[str, str]], runs: dict[str, dict[str, dict[str, str]]]) -> None:
    """Every variant gives the files of ``base``, and changes the probes it should."""
    bad = {name: _differences(base["files"], got["files"]) for name, got in runs.items()}
    assert not any(bad.values()), "bytes differ from the run with nothing set: " + "; ".join(
        f"{name}: {', '.join(items[:6])}" for name, items in bad.items() if items)
    inert = [f"{name}: {probe}" for name, (_, probes) in _variants().items() for probe in probes
             if runs[name]["probes"][probe] == base["probes"][probe]]
    assert not inert, "a variant did not change what it should (it proves nothing): " + "; ".join(inert)


def test_meshes_and_exported_scenes_are_the_same_bytes_under_every_kernel():
    base, runs = _all(renders=False)
    assert any(k.startswith("scene file ") and k.endswith(".ply") for k in base["files"])  # it looked at meshes
    assert any(k.startswith("povray scene ") for k in base["files"])
    _check(base, runs)


@pytest.mark.slow
def test_native_renders_and_bakes_are_the_same_bytes_under_every_kernel():
    base, runs = _all(renders=True)
    files = base["files"]
    assert "baked normal map" in files and any(k.startswith("native render ") for k in files)
    assert any(k.endswith("256x256x4") for k in files) and any(k.endswith(" png") for k in files)
    _check(base, runs)


def test_no_blas_call_in_the_package():
    """``@``, ``np.dot``, ``np.linalg.inv``/``solve``/``det`` and the norm of a 1-D vector go to BLAS or
    LAPACK, whose kernels round differently; phongref.linalg does the same without them."""
    root = Path(__file__).resolve().parents[1] / "phongref"
    pattern = re.compile(r"(?<![\w.])np\.(dot|matmul|inner|tensordot|vdot)\(|np\.linalg\.(inv|solve|det|pinv|lstsq)\("
                         r"|\S @ \S|np\.linalg\.norm\([^,()]*(\([^()]*\))?[^,()]*\)")
    found = []
    for path in sorted(root.rglob("*.py")):
        if path.name == "linalg.py" or "mitsuba" in path.parts:  # Mitsuba's own @ (ScalarTransform4d) is not numpy's
            continue
        for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#", 1)[0]
            if pattern.search(code) and '"""' not in code and ">>>" not in code:
                found.append(f"{path.relative_to(root.parent)}:{lineno}: {line.strip()}")
    assert not found, "\n".join(found)


#: Transcendental calls left to numpy or the C library, each with why what it computes reaches no file
#: bit for bit (``path``: the calls' text).
LIBM_ALLOWED = {
    "phongref/compare/metrics.py": ("math.log10(",),  # PSNR: printed to a few digits, judged by a threshold
    "phongref/compare/thresholds.py": ("math.log10(",),  # rounding thresholds for printing, PSNR bounds
    "phongref/compare/check.py": ("colour.cctf_decoding(",),  # a PNG decoded for a comparison, not written
    "phongref/scene/parse.py": ("math.log10(", "math.hypot("),  # a message's digit count; a length check (CPython's
    # hypot is its own exact-arithmetic algorithm, not libm's)
    "phongref/models.py": ("np.log2(",),  # log2 of a power of two (the underflow bound): exact everywhere
    "phongref/scene/meshes.py": ("math.dist(",),  # np.allclose of the icosahedron's edge lengths to 2
}


def test_no_libm_transcendental_in_the_package():
    """numpy's and the C library's sin, cos, exp, log, power… round differently on different CPUs;
    phongref.elementary computes them the same everywhere. (``x ** y`` of Python floats is C's pow too;
    this text search does not see it.)"""
    root = Path(__file__).resolve().parents[1] / "phongref"
    names = ("sin|cos|tan|arcsin|arccos|arctan|arctan2|sinh|cosh|tanh|exp|exp2|expm1|log|log2|log10|log1p"
             "|power|float_power|hypot|cbrt|asin|acos|atan|atan2|pow|dist")
    pattern = re.compile(rf"(?<![\w.])(np|numpy|math)\.({names})\(|colour\.(cctf|eotf|oetf)\w*\(")
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).as_posix()
        if path.name == "elementary.py" or "mitsuba" in path.parts:  # Mitsuba computes with drjit, its own maths
            continue
        for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#", 1)[0]
            for m in pattern.finditer(code):
                if '"""' in code or ">>>" in code or any(a in m.group(0) for a in LIBM_ALLOWED.get(rel, ())):
                    continue
                found.append(f"{rel}:{lineno}: {line.strip()}")
    assert not found, "\n".join(found)
