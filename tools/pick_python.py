"""Print the interpreter ``make`` builds ``.venv`` with: the fastest build of ``python3``'s version.

The flight loop is Python-bound. One CPython version can be built in ways that differ by a
quarter on pure Python code: distributions commonly link the interpreter statically (many also
build it with profile-guided optimisation and LTO), while a plain source build (pyenv's
default) runs without either and through a shared ``libpython.so``. On the project machines the static Debian 3.11.2 flies the bench's
push 5-8 % faster than pyenv's shared 3.11.7, bit for bit (docs/performance.md).

Candidates are ``python3`` (the first on PATH: it sets the version, so the venv takes the same
wheels) and every ``python3`` or ``python3.X`` of that version on PATH or in /usr/local/bin and
/usr/bin. Each is asked for its version, whether it maps a ``libpython`` shared library (Linux;
unknown elsewhere) and whether it has ``venv``. The first candidate that is not shared wins,
else ``python3`` itself. Nothing is installed or changed. Usage (what the Makefile runs)::

    python3 tools/pick_python.py        # prints e.g. /usr/bin/python3.11
    python3 tools/pick_python.py --all  # one JSON line per candidate, to see why
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

_PROBE = r"""
import json, os, sys
shared = None
try:
    with open("/proc/self/maps") as f:
        shared = any("libpython" in line for line in f)
except OSError:
    pass
try:
    import ensurepip, venv  # noqa: F401
    has_venv = True
except ImportError:
    has_venv = False
print(json.dumps({"exe": os.path.realpath(sys.executable), "version": list(sys.version_info[:2]),
                  "patch": sys.version_info[2], "shared": shared, "venv": has_venv}))
"""


def probe(path: str) -> dict | None:
    """What the interpreter at ``path`` says of itself, or None when it does not run."""
    try:
        out = subprocess.run([path, "-c", _PROBE], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    try:
        info = json.loads(out.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return None
    return {"path": path, **info}


def candidates(names: list[str]) -> list[str]:
    """Each name in every PATH directory, then /usr/local/bin and /usr/bin, in that order."""
    dirs = [d for d in os.environ.get("PATH", "").split(os.pathsep) if d] + ["/usr/local/bin", "/usr/bin"]
    seen, out = set(), []
    for d in dirs:
        for n in names:
            p = os.path.join(d, n)
            if p not in seen and os.path.isfile(p) and os.access(p, os.X_OK):
                seen.add(p)
                out.append(p)
    return out


def main(argv: list[str]) -> int:
    show_all = "--all" in argv
    ref = next((probe(p) for p in candidates(["python3"])), None)
    if ref is None:
        print("python3")
        return 0
    major, minor = ref["version"]
    found, exes = [], set()
    for p in candidates(["python3", f"python{major}.{minor}"]):
        info = probe(p)
        if info is None or info["exe"] in exes:
            continue
        exes.add(info["exe"])
        found.append(info)
        if show_all:
            print(json.dumps(info))
    usable = [i for i in found if i["version"] == [major, minor] and i["venv"]]
    best = next((i for i in usable if i["shared"] is False), usable[0] if usable else ref)
    if not show_all:
        print(best["path"])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
