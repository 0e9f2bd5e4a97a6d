"""bench.jit: the kernels' cache follows the sources they call (numba's own cache checks
only the kernel's file: numba's docs, "Notes on Caching")."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bench import jit

HELPER = """
from bench.jit import njit

@njit(cache=True)
def value():
    return {}
"""

KERNEL = """
from numba import types  # an import from outside the package: not followed
from pkg.helper import (
    value,
)

from bench.jit import njit

@njit(cache=True)
def kernel():
    return 10 * value()
"""


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text(HELPER.format(1))
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "other.py").write_text("x = 1\n")
    return pkg


def _kernel_in_fresh_process(tmp_path: Path) -> int:
    env = os.environ | {"NUMBA_CACHE_DIR": str(tmp_path / "cache"),
                        "PYTHONPATH": os.pathsep.join([str(tmp_path), str(jit.PACKAGE_DIR.parent)])}
    out = subprocess.run([sys.executable, "-c", "from pkg.kernel import kernel; print(kernel())"],
                         env=env, capture_output=True, text=True, check=True)
    return int(out.stdout)


def test_imported_files_follow_the_package_transitively(tmp_path):
    pkg = _package(tmp_path)
    (pkg / "helper.py").write_text(HELPER.format(1) + "import pkg.other as o\n")
    files = jit.imported_files(pkg / "kernel.py")
    assert {p.name for p in files if p.parent == pkg} == {"kernel.py", "helper.py", "other.py",
                                                          "__init__.py"}
    assert jit.PACKAGE_DIR / "jit.py" in files  # from bench.jit import njit


def test_relative_imports_and_commented_lines_are_followed(tmp_path):
    pkg = _package(tmp_path)
    (pkg / "sub").mkdir()
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "rel.py").write_text(
        "from .. import other  # a comment\n"
        "from ..helper import (  # the helper\n"
        "    value,  # its kernel\n"
        ")\n")
    files = jit.imported_files(pkg / "sub" / "rel.py")
    assert {p.relative_to(pkg).as_posix() for p in files if pkg in p.parents} == {
        "sub/rel.py", "__init__.py", "other.py", "helper.py"}


def test_key_changes_with_a_callee_not_with_an_unrelated_module(tmp_path):
    pkg = _package(tmp_path)
    key = jit.source_key(pkg / "kernel.py")
    (pkg / "other.py").write_text("x = 2\n")
    jit._digest.cache_clear()
    assert jit.source_key(pkg / "kernel.py") == key
    (pkg / "helper.py").write_text(HELPER.format(2))
    jit._digest.cache_clear()
    assert jit.source_key(pkg / "kernel.py") != key


def test_an_edited_helper_reaches_the_cached_kernel_that_calls_it(tmp_path):
    """The case numba's own cache misses: the kernel's file unchanged, its callee edited.
    Each run is a fresh process loading what the previous one cached."""
    pkg = _package(tmp_path)
    assert _kernel_in_fresh_process(tmp_path) == 10
    assert _kernel_in_fresh_process(tmp_path) == 10  # from the cache
    (pkg / "helper.py").write_text(HELPER.format(2))
    assert _kernel_in_fresh_process(tmp_path) == 20
    # the kernel module's directory for the old sources is gone: one per module
    dirs = [d.name for d in (tmp_path / "cache").iterdir()]
    assert sorted(re.sub(r"-.*", "", d) for d in dirs) == ["helper", "kernel"]


def test_every_bench_kernel_is_cached_through_bench_jit():
    """No module takes numba's `njit` directly (its cache would not see the helpers)."""
    direct = [str(p) for p in jit.PACKAGE_DIR.rglob("*.py")
              if re.search(r"^from numba import .*\bnjit\b|numba\.njit\(", p.read_text(), re.M)
              and p.name != "jit.py"]
    assert direct == []


def test_an_unwritable_package_falls_back_to_the_user_cache(tmp_path, monkeypatch):
    pkg = _package(tmp_path)
    (tmp_path / "file").write_text("")  # a directory cannot be made under a file
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(jit, "PACKAGE_DIR", tmp_path / "file" / "bench")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    here = jit.cache_dir(str(pkg / "kernel.py"))
    assert here.parent == tmp_path / "home" / ".cache" / "prox1-bench" / "numba"
    assert here.is_dir()


def test_a_kernel_without_a_source_file_is_left_to_numba():
    """Code from a string has no file to hash: numba's own handling (it compiles without a
    cache, and refuses ``cache=True`` with its own message)."""
    namespace = {"njit": jit.njit}
    exec(compile("@njit(cache=False)\ndef f():\n    return 3\n", "<cell>", "exec"), namespace)
    assert namespace["f"]() == 3
    with pytest.raises(RuntimeError, match="no locator available"):
        exec(compile("@njit(cache=True)\ndef g():\n    return 4\n", "<cell>", "exec"),
             namespace)
