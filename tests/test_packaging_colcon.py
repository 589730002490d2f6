"""Packaging: the package builds with colcon (from the test venv) into a temporary workspace, in normal
and --symlink-install mode, and `ros2 run`'s lookup finds every executable; `pip install .` works on
the same tree. No rclpy here (ament_index_python is pure Python)."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
EXECUTABLES = sorted(PYPROJECT["project"]["scripts"])
BIN = Path(sys.executable).parent
IGNORE = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.egg-info", "build", "install", "log",
                                ".pytest_cache", ".hypothesis", "bags", "reports")


def _copy_source(dest: Path) -> Path:
    """Copy the source tree (the build writes egg-info next to setup.py: keep it out of the repo)."""
    src = dest / "src" / "hybrid_sim"
    shutil.copytree(REPO, src, ignore=IGNORE)
    return src


def _colcon() -> str:
    exe = BIN / "colcon"
    assert exe.is_file(), f"colcon is not installed in the test venv ({BIN}); install the [test] extra"
    return str(exe)


@pytest.fixture(scope="module", params=["install", "symlink-install"])
def colcon_install(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    ws = tmp_path_factory.mktemp(f"ws-{request.param}")
    _copy_source(ws)
    cmd = [_colcon(), "build", "--event-handlers", "console_direct-"]
    if request.param == "symlink-install":
        cmd.append("--symlink-install")
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"colcon build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    return request.param, ws / "install"


def test_colcon_installs_every_executable_where_ros2_run_looks(colcon_install: tuple[str, Path]) -> None:
    mode, install = colcon_install
    prefix = install / "hybrid_sim"
    for exe in EXECUTABLES:
        path = prefix / "lib" / "hybrid_sim" / exe
        assert path.is_file(), f"{mode}: missing {path}"
        assert os.access(path, os.X_OK), f"{mode}: {path} is not executable"
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "hybrid_sim"
    assert marker.exists(), f"{mode}: missing ament index marker {marker}"
    package_xml = prefix / "share" / "hybrid_sim" / "package.xml"
    assert "<name>hybrid_sim</name>" in package_xml.read_text()
    for rel in ("launch/sim.launch.py", "config/prius_gen2.yaml", "config/prius_gen4.yaml", "pyproject.toml"):
        assert (prefix / "share" / "hybrid_sim" / rel).exists(), f"{mode}: missing share/hybrid_sim/{rel}"
    if mode == "symlink-install":
        assert package_xml.is_symlink()


def _clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH")}
    return env


def _sourced(install: Path, *cmd: str) -> list[str]:
    """Run cmd the way a user of the workspace does: after sourcing install/local_setup.sh."""
    return ["sh", "-c", '. "$0/local_setup.sh" && exec "$@"', str(install), *cmd]


LOOKUP = """
import os, sys
from ament_index_python.packages import get_package_prefix, get_package_share_directory
prefix = get_package_prefix('hybrid_sim')
print('PREFIX', prefix)
print('SHARE', get_package_share_directory('hybrid_sim'))
for exe in sys.argv[1:]:
    path = os.path.join(prefix, 'lib', 'hybrid_sim', exe)
    print('EXE', exe, os.path.isfile(path) and os.access(path, os.X_OK))
import hybrid_sim.isolation as iso
print('MODULE', iso.__file__)
print('PROFILE', iso.PROFILE_PATH.is_file())
"""


def test_ament_index_lookup_finds_package_and_executables(colcon_install: tuple[str, Path]) -> None:
    mode, install = colcon_install
    prefix = install / "hybrid_sim"
    site = next(prefix.glob("lib/python3*/site-packages"))
    proc = subprocess.run(_sourced(install, sys.executable, "-c", LOOKUP, *EXECUTABLES), cwd=install,
                          env=_clean_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    assert Path(lines["PREFIX"]) == prefix
    assert Path(lines["SHARE"]) == prefix / "share" / "hybrid_sim"
    exes = [line.split()[1:] for line in proc.stdout.splitlines() if line.startswith("EXE")]
    assert exes == [[exe, "True"] for exe in EXECUTABLES]
    # the installed package is the one imported (not the source tree), with its DDS profile
    module = Path(lines["MODULE"])
    if mode == "install":
        assert site in module.parents, module
    else:
        assert "src" in module.parts or "build" in module.parts, module
    assert lines["PROFILE"] == "True"


def test_installed_console_script_runs(colcon_install: tuple[str, Path]) -> None:
    mode, install = colcon_install
    prefix = install / "hybrid_sim"
    proc = subprocess.run(_sourced(install, str(prefix / "lib" / "hybrid_sim" / "hybrid-sim"), "--help"),
                          cwd=install, env=_clean_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "demo" in proc.stdout


def _can_build_without_isolation() -> bool:
    # setuptools < 70.1 needs the `wheel` package for bdist_wheel
    return importlib.util.find_spec("wheel") is not None


def test_pip_install_dot_into_a_prefix(tmp_path: Path) -> None:
    src = _copy_source(tmp_path)
    target = tmp_path / "prefix"
    # --ignore-installed: without it pip first UNINSTALLS the project from the running venv (the
    # editable install with its console scripts), breaking every later test that starts a node
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--ignore-installed",
           "--prefix", str(target), str(src)]
    if _can_build_without_isolation():
        cmd.insert(4, "--no-build-isolation")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-4000:]
    site = next(target.glob("lib/python3*/site-packages"))
    assert (site / "hybrid_sim" / "dds" / "shm_only.xml").is_file()
    assert (site / "hybrid_sim" / "interface" / "topics.py").is_file()
    assert (target / "share" / "hybrid_sim" / "package.xml").is_file()
    assert (target / "share" / "ament_index" / "resource_index" / "packages" / "hybrid_sim").is_file()
    for exe in EXECUTABLES:
        assert (target / "bin" / exe).is_file(), f"pip install . did not install the console script {exe}"
        assert (BIN / exe).is_file(), f"pip install --prefix removed {exe} from the test venv"
