"""What a run was made with: Python, the main packages and the commit of the code.

One dict for every record of a run (the demo's ``metrics.json`` and report, the ``machine``
of the bench JSON, the ``aerotact`` metadata record of each flight log); each record adds its
own keys to it.
"""

from __future__ import annotations

import importlib.metadata as md
import platform
import subprocess
from pathlib import Path

import aerotact

__all__ = ["PACKAGES", "SIMD_FLAGS", "cpu_info", "has_vnni", "run_metadata"]

# The installed distributions (pip names) whose versions are recorded, besides aerotact.
PACKAGES = ("numpy", "scipy", "mujoco", "torch", "torchvision", "onnxruntime", "opencv-python-headless",
            "scikit-learn", "h5py", "foxglove-sdk", "mcap", "jax")

# The CPU features that change what the numerical code runs (and so its timings, and where a
# kernel's sums are not exact, its results): x86's vector widths and int8/bf16 dot products,
# ARM's. A trained model and an int8 graph's likelihoods can differ between CPUs without and
# with AVX-512 or VNNI (docs/texture.md), so the records name them.
SIMD_FLAGS = ("avx2", "fma", "avx512f", "avx512bw", "avx512_vnni", "avx_vnni", "avx512_bf16", "amx_int8",
              "amx_bf16", "asimd", "asimddp", "sve", "sve2")


def run_metadata() -> dict[str, str | None]:
    """Versions of Python, aerotact and the main packages, and the git commit of the code.

    Returns
    -------
    dict
        ``python``: the interpreter's version (``"3.11.7"``); ``platform``:
        ``platform.platform()``; ``aerotact``: the imported package's ``__version__``; one
        key per name in ``PACKAGES``: the installed distribution's version, None when it is
        not installed; ``git_commit``: the short commit of the checkout the code is imported
        from, with ``-dirty`` when tracked files differ from it, None outside a checkout or
        without git (git's own messages are not shown).
    """
    out: dict[str, str | None] = {"python": platform.python_version(), "platform": platform.platform(),
                                  "aerotact": aerotact.__version__}
    for pkg in PACKAGES:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    out["git_commit"] = _git_commit(Path(aerotact.__file__).resolve().parent)
    out.update(cpu_info())
    return out


def cpu_info(cpuinfo: str | None = None) -> dict[str, str | None]:
    """The processor, from ``/proc/cpuinfo`` (or the text ``cpuinfo``): ``cpu_model`` (its
    ``model name``; a virtual machine often hides the part, "AMD EPYC"), ``cpu_family_model``
    (x86's ``family/model``, e.g. ``"25/1"`` for AMD Zen 3, ``"25/17"`` for Zen 4) and
    ``cpu_simd`` (the :data:`SIMD_FLAGS` it has, space-separated, in that order). None where
    the system does not say (not Linux)."""
    out: dict[str, str | None] = {"cpu_model": None, "cpu_family_model": None, "cpu_simd": None}
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            return out
    first = cpuinfo.split("\n\n", 1)[0]  # the first processor's block (all cores alike here)
    fields: dict[str, str] = {}
    for line in first.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields.setdefault(key.strip(), value.strip())
    out["cpu_model"] = fields.get("model name") or fields.get("Model") or None
    if "cpu family" in fields and "model" in fields:
        out["cpu_family_model"] = f"{fields['cpu family']}/{fields['model']}"
    flags = (fields.get("flags") or fields.get("Features") or "").split()
    if flags:
        out["cpu_simd"] = " ".join(f for f in SIMD_FLAGS if f in flags)
    return out


def has_vnni(cpu_simd: str | None) -> bool:
    """Whether ``cpu_simd`` (:func:`cpu_info`'s) has an x86 int8 dot product, AVX512-VNNI or
    AVX-VNNI: onnxruntime's int8 convolutions then sum their products exactly in 32 bits (without
    it, AVX2's u8s8 kernels add them in pairs in 16 bits with saturation)."""
    flags = (cpu_simd or "").split()
    return "avx512_vnni" in flags or "avx_vnni" in flags


def _git_commit(where: Path) -> str | None:
    """Short commit (``-dirty`` when tracked files changed) of the checkout holding ``where``."""

    def git(*args: str) -> subprocess.CompletedProcess:
        # --no-optional-locks: `git status` must not take the index lock of a checkout in use
        return subprocess.run(["git", "--no-optional-locks", "-C", str(where), *args], capture_output=True,
                              text=True, timeout=5)

    try:
        rev = git("rev-parse", "--short", "HEAD")
        if rev.returncode != 0:
            return None
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return None
    return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
