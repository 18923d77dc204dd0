"""``tools/pick_python.py``: the interpreter ``make`` builds ``.venv`` with."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "tools" / "pick_python.py"


def _version(exe: str) -> list[int]:
    out = subprocess.run([exe, "-c", "import sys; print(sys.version_info[0], sys.version_info[1])"],
                         capture_output=True, text=True, check=True)
    return [int(x) for x in out.stdout.split()]


@pytest.mark.skipif(shutil.which("python3") is None, reason="no python3 on PATH")
def test_it_picks_python3s_version_with_venv_and_prefers_a_static_build():
    pick = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, check=True).stdout.strip()
    assert pick and os.access(pick, os.X_OK), pick
    # the same minor version as python3: the venv takes the same wheels
    assert _version(pick) == _version(shutil.which("python3"))
    rows = [json.loads(line) for line in subprocess.run([sys.executable, str(SCRIPT), "--all"], capture_output=True,
                                                        text=True, check=True).stdout.splitlines()]
    assert rows and all({"path", "exe", "version", "shared", "venv"} <= set(r) for r in rows)
    chosen = next(r for r in rows if r["path"] == pick)
    assert chosen["venv"]
    if any(r["shared"] is False and r["venv"] and r["version"] == chosen["version"] for r in rows):
        assert chosen["shared"] is False  # a statically linked build wins where there is one

