"""Everything phongref writes to disk is the same bytes whatever BLAS kernel or CPU features run it.

OpenBLAS picks its kernel by the CPU, and ``OPENBLAS_CORETYPE`` overrides
the choice (set on some machines because older OpenBLAS builds misbehave
there): a Haswell kernel fuses multiply-adds that a SkylakeX one rounds
apart. numpy dispatches its own loops by CPU feature, and
``NPY_DISABLE_CPU_FEATURES`` makes it take the loops of an older CPU. Each
variant below runs ``tests/fingerprint.py`` in a fresh interpreter and must
give the bytes of the run with nothing set.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

SCRIPT = Path(__file__).with_name("fingerprint.py")
#: OpenBLAS kernels of x86-64 CPUs old and new (OpenBLAS's ``driver/others/dynamic.c`` names).
CORETYPES = ("Haswell", "Zen", "Prescott", "SkylakeX")


def _numpy_dispatch() -> list[str]:
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def _variants() -> dict[str, dict[str, str]]:
    variants = {f"OPENBLAS_CORETYPE={c}": {"OPENBLAS_CORETYPE": c} for c in CORETYPES}
    found = _numpy_dispatch()
    if found:  # numpy's loops for the baseline CPU only (and an old BLAS kernel with them)
        variants["numpy baseline loops"] = {"NPY_DISABLE_CPU_FEATURES": " ".join(found),
                                            "OPENBLAS_CORETYPE": "Prescott"}
    return variants


def _run(env_extra: dict[str, str], renders: bool) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    env.update(env_extra)
    args = [sys.executable, str(SCRIPT)] + (["--renders"] if renders else [])
    done = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout)


def _all(renders: bool) -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    variants = _variants()
    with ThreadPoolExecutor(2) as pool:
        base = pool.submit(_run, {}, renders)
        runs = {name: pool.submit(_run, env, renders) for name, env in variants.items()}
        return base.result(), {name: run.result() for name, run in runs.items()}


def _differences(base: dict[str, str], other: dict[str, str]) -> list[str]:
    return sorted(k for k in base.keys() | other.keys() if base.get(k) != other.get(k))


def test_meshes_and_exported_scenes_are_the_same_bytes_under_every_kernel():
    base, runs = _all(renders=False)
    assert any(k.startswith("scene file ") and k.endswith(".ply") for k in base)  # it looked at meshes
    bad = {name: _differences(base, got) for name, got in runs.items()}
    assert not any(bad.values()), "bytes differ from the run with nothing set: " + "; ".join(
        f"{name}: {', '.join(items[:6])}" for name, items in bad.items() if items)


@pytest.mark.slow
def test_native_renders_and_bakes_are_the_same_bytes_under_every_kernel():
    base, runs = _all(renders=True)
    assert "baked normal map" in base and any(k.startswith("native render ") for k in base)
    bad = {name: _differences(base, got) for name, got in runs.items()}
    assert not any(bad.values()), "bytes differ from the run with nothing set: " + "; ".join(
        f"{name}: {', '.join(items[:6])}" for name, items in bad.items() if items)


def test_no_blas_call_in_the_package():
    """``@``, ``np.dot``, ``np.linalg.inv``/``solve``/``det`` and the norm of a 1-D vector go to BLAS or
    LAPACK, whose kernels round differently; phongref.linalg does the same without them."""
    import re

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
