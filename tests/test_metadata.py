"""run_metadata: its keys, the CPU's model and vector features from /proc/cpuinfo (x86, ARM,
none), and the git commit in a checkout, a changed one, outside one and without git (never an
error, never a message)."""

import shutil
import subprocess

import pytest

from aerotact import __version__
from aerotact.metadata import PACKAGES, _git_commit, cpu_info, has_vnni, run_metadata

needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git not installed")


def test_keys():
    m = run_metadata()
    assert list(m) == ["python", "platform", "aerotact", *PACKAGES, "git_commit", "cpu_model", "cpu_family_model",
                       "cpu_simd"]
    assert m["aerotact"] == __version__ and m["numpy"] and m["python"].count(".") == 2


_X86 = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 25
model\t\t: 17
model name\t: AMD EPYC 9R14
flags\t\t: fpu sse4_2 avx fma avx2 avx512f avx512bw avx512_bf16 avx512_vnni

processor\t: 1
model name\t: another
flags\t\t: fpu
"""
_ARM = """processor\t: 0
BogoMIPS\t: 243.75
Features\t: fp asimd evtstrm aes asimddp sve
CPU implementer\t: 0x41
"""


def test_cpu_info_names_the_first_processor_and_its_vector_features():
    assert cpu_info(_X86) == {"cpu_model": "AMD EPYC 9R14", "cpu_family_model": "25/17",
                              "cpu_simd": "avx2 fma avx512f avx512bw avx512_vnni avx512_bf16"}
    assert cpu_info(_ARM) == {"cpu_model": None, "cpu_family_model": None, "cpu_simd": "asimd asimddp sve"}
    assert cpu_info("") == {"cpu_model": None, "cpu_family_model": None, "cpu_simd": None}
    assert cpu_info(_X86.replace("avx2 avx512f avx512bw avx512_bf16 avx512_vnni", "")) == {
        "cpu_model": "AMD EPYC 9R14", "cpu_family_model": "25/17", "cpu_simd": "fma"}


def test_has_vnni_names_the_x86_int8_dot_products():
    assert has_vnni(cpu_info(_X86)["cpu_simd"]) and has_vnni("avx2 fma avx_vnni")
    assert not has_vnni("avx2 fma avx512f") and not has_vnni("asimd asimddp") and not has_vnni(None)


def _git(repo, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(repo), *args], check=True,
                   capture_output=True)


@needs_git
def test_commit_clean_then_dirty(tmp_path):
    _git(tmp_path, "init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    _git(tmp_path, "add", "a.py")
    _git(tmp_path, "commit", "-q", "-m", "a")
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    assert _git_commit(tmp_path) == head
    (tmp_path / "new.py").write_text("")  # untracked files do not count
    assert _git_commit(tmp_path) == head
    (tmp_path / "a.py").write_text("x = 2\n")
    assert _git_commit(tmp_path) == head + "-dirty"


@needs_git
def test_outside_a_checkout_and_without_git(tmp_path, monkeypatch, capfd):
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    assert _git_commit(tmp_path) is None
    monkeypatch.setenv("PATH", str(tmp_path))  # no git on the PATH
    assert _git_commit(tmp_path) is None
    assert capfd.readouterr() == ("", "")
