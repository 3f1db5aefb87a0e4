"""phongref installed the way users install it (issue 18, part 6): built as a wheel, installed into a
fresh virtual environment and run from another folder, every command finds its stored references
(the checkout's top-level reference/, packaged as phongref/_reference/), never rewrites the installed
package, and the numba kernels run where the package folder cannot be written."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from phongref.native import numba_cache
from phongref.scene import tomllib

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_every_package_and_the_references_are_in_the_wheel():
    config = _pyproject()["tool"]["setuptools"]
    shipped = [p for p in (ROOT / "phongref").rglob("*.py") if "__pycache__" not in p.parts]
    shipped += [p for pattern in config["package-data"]["phongref"] for p in (ROOT / "phongref").glob(pattern)
                if p.is_file()]
    folders = {".".join(p.parent.relative_to(ROOT).parts) for p in shipped}
    references = {"phongref._reference.scenes", "phongref._reference.images"}
    assert sorted(set(config["packages"]) - references) == sorted(folders)
    assert references <= set(config["packages"])
    assert config["package-dir"] == {"phongref._reference": "reference"}
    assert all(config["package-data"][name] == ["*"] for name in references)
    stored = [p.relative_to(ROOT / "reference") for p in (ROOT / "reference").rglob("*") if p.is_file()]
    assert stored and all(len(p.parts) == 2 and p.parts[0] in ("scenes", "images") for p in stored)


def test_numba_gets_a_private_cache_where_none_can_be_written(tmp_path, monkeypatch):
    import numba.core.config

    blocker = tmp_path / "a file"
    blocker.write_text("")
    monkeypatch.setattr(numba_cache, "IN_TREE", blocker / "__pycache__")  # cannot be made
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker / "cache"))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", numba.core.config.CACHE_DIR)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    folder = numba_cache.choose_cache_dir()
    assert folder == str(tmp_path / f"phongref-numba-{os.getuid()}")
    assert os.environ["NUMBA_CACHE_DIR"] == folder == numba.core.config.CACHE_DIR
    assert (os.stat(folder).st_mode & 0o777) == 0o700
    assert numba_cache.choose_cache_dir() is None  # the variable is set now: left alone
    # A folder of that name others may write is not used: numba loads code from it.
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    os.chmod(folder, 0o777)
    other = numba_cache.choose_cache_dir()
    assert other != folder and Path(other).parent == tmp_path and (os.stat(other).st_mode & 0o777) == 0o700


def _bdist_wheel_here() -> bool:
    """Whether this environment's setuptools can build a wheel without a build environment."""
    try:
        import setuptools.command.bdist_wheel  # noqa: F401 - setuptools >= 70.1
        return True
    except ImportError:
        try:
            import wheel.bdist_wheel  # noqa: F401
            return True
        except ImportError:
            return False


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PHONGREF_REFERENCE_DIR", "PYTHONPATH", "NUMBA_CACHE_DIR", "VIRTUAL_ENV")}
    return env | extra


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A wheel of this checkout installed (without its dependencies: those of this environment) into a
    fresh venv; the venv's folder, its phongref package folder and an empty folder to run in."""
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    for name in ("phongref", "reference"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    build = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", str(base / "dist"), str(src)]
    if _bdist_wheel_here():
        build.insert(4, "--no-build-isolation")
    proc = subprocess.run(build, capture_output=True, text=True, timeout=600, env=_env())
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    (wheel,) = (base / "dist").glob("phongref-*.whl")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True, timeout=300)
    proc = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--no-deps", "--no-index",
                           str(wheel)], capture_output=True, text=True, timeout=600, env=_env())
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    elsewhere = base / "elsewhere"
    elsewhere.mkdir()
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import phongref; print(phongref.__file__)"],
                           capture_output=True, text=True, cwd=elsewhere, env=_env(), check=True, timeout=120)
    package = Path(where.stdout.strip()).parent
    assert package.is_relative_to(venv), package  # the wheel's copy, not this checkout
    return venv, package, elsewhere


def _phongref(installed, *argv: str, **env: str) -> subprocess.CompletedProcess:
    venv, _, elsewhere = installed
    return subprocess.run([str(venv / "bin" / "phongref"), *argv], capture_output=True, text=True,
                          cwd=elsewhere, env=_env(**env), timeout=600)


@pytest.mark.slow
def test_the_installed_wheel_finds_its_references(installed):
    _, package, _ = installed
    assert (package / "_reference" / "images" / "phong.exr").is_file()
    assert (package / "_reference" / "scenes" / "phong.xml").is_file()
    proc = _phongref(installed, "compare", "phong")
    assert proc.returncode == 0 and "1 passed, 0 failed (against reference" in proc.stdout, proc.stderr
    proc = _phongref(installed, "references", "phong")
    assert proc.returncode == 0 and "up to date" in proc.stdout, proc.stdout + proc.stderr


@pytest.mark.slow
def test_the_installed_wheel_never_rewrites_its_package(installed, tmp_path):
    _, package, _ = installed
    before = {p: p.stat().st_mtime_ns for p in (package / "_reference").rglob("*")}
    proc = _phongref(installed, "references", "--update", "phong")
    (line,) = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and "PHONGREF_REFERENCE_DIR=DIR" in line and str(package) in line
    assert {p: p.stat().st_mtime_ns for p in (package / "_reference").rglob("*")} == before
    proc = _phongref(installed, "references", "--update", "phong", PHONGREF_REFERENCE_DIR=str(tmp_path / "r"))
    assert proc.returncode == 0 and f"rewritten under {tmp_path / 'r'}/" in proc.stdout, proc.stderr
    assert (tmp_path / "r" / "images" / "phong.exr").is_file()
    proc = _phongref(installed, "compare", "phong", PHONGREF_REFERENCE_DIR=str(tmp_path / "r"))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _read_only_mounts() -> bool:
    """Whether read-only bind mounts can be made here (root with mount namespaces): as root, a folder
    without write bits is still written."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True, timeout=60)
    return probe.returncode == 0


@pytest.mark.slow
@pytest.mark.parametrize("user_cache", ["writable", "read-only"])
def test_numba_kernels_run_from_a_read_only_package(installed, user_cache, tmp_path):
    """A mesh render compiles (and caches) the BVH and film kernels; the package folder is read-only,
    and so, in the second case, is the user's cache folder."""
    venv, package, elsewhere = installed
    cache = tmp_path / "cache"
    cache.mkdir()
    read_only = [package] + ([cache] if user_cache == "read-only" else [])
    argv = [str(venv / "bin" / "phongref"), "render", "teapot", "-o", str(tmp_path / "t.png"),
            "--width", "64", "--height", "48"]
    env = _env(XDG_CACHE_HOME=str(cache), HOME=str(cache), MPLCONFIGDIR=str(tmp_path / "mpl"),
               TMPDIR=str(tmp_path))
    if _read_only_mounts():
        mounts = " && ".join(f"mount --bind '{p}' '{p}' && mount -o remount,bind,ro '{p}'" for p in read_only)
        command = ["unshare", "-m", "sh", "-c", f"{mounts} && exec \"$@\"", "sh", *argv]
    elif os.geteuid() != 0:
        for p in read_only:
            for q in [p, *p.rglob("*")]:
                if q.is_dir():
                    q.chmod(0o555)
        command = argv
    else:
        pytest.skip("root without mount namespaces: no folder here is read-only to this process")
    try:
        proc = subprocess.run(command, capture_output=True, text=True, cwd=elsewhere, env=env, timeout=600)
    finally:
        for p in read_only:
            for q in [p, *p.rglob("*")]:
                if q.is_dir():
                    q.chmod(0o755)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-3000:]
    assert not list(package.rglob("*.nbi"))  # nothing was written into the package
    kept = list((cache / "numba").rglob("*.nbi")) if user_cache == "writable" else \
        list((tmp_path / f"phongref-numba-{os.getuid()}").rglob("*.nbi"))
    assert kept, "the kernels were not cached"
