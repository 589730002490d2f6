"""`pip install .` ships msg_defs/ (data files under share/hybrid_sim/msg_defs) and the installed
package finds them without the source tree and without any .msg files of ROS."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
IGNORE = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.egg-info", "build", "install", "log", "bags", "reports")

PROBE = """
import json, sys
from hybrid_sim.bag import msgdefs
from hybrid_sim.interface.topics import TOPIC_TYPES
print(json.dumps({
    "module": msgdefs.__file__,
    "dirs": [str(d) for d in msgdefs.msg_defs_dirs() if d.is_dir()],
    "texts": {t: msgdefs.shipped_full_text(t) for t in sorted(set(TOPIC_TYPES.values()))},
}))
"""


def test_pip_install_ships_msg_defs_and_the_installed_package_finds_them(tmp_path: Path) -> None:
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=IGNORE)
    prefix = tmp_path / "prefix"
    # --ignore-installed: without it pip uninstalls the project from the running test venv first
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--ignore-installed", "--prefix", str(prefix), str(src)]
    if importlib.util.find_spec("wheel") is not None:  # setuptools < 70.1 needs it without isolation
        cmd.insert(4, "--no-build-isolation")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-4000:]
    shipped = prefix / "share" / "hybrid_sim" / "msg_defs"
    assert sorted(p.name for p in shipped.glob("*.msg")) == sorted(p.name for p in (REPO / "msg_defs").glob("*.msg"))
    site = next(prefix.glob("lib/python3*/site-packages"))
    # no source tree, no ROS share dirs: an empty AMENT_PREFIX_PATH and a cwd outside the repo
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH")}
    env["PYTHONPATH"] = str(site)
    probe = subprocess.run([sys.executable, "-c", PROBE], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    import json

    out = json.loads(probe.stdout)
    assert Path(out["module"]).is_relative_to(site)
    assert out["dirs"][0] == str(shipped)
    for type_name, text in out["texts"].items():
        from hybrid_sim.bag import msgdefs

        assert text == (REPO / "msg_defs" / msgdefs.definition_file_name(type_name)).read_text()
