"""numba's `njit`, with its on-disk cache keyed on every source a kernel can call.

numba's cache (``cache=True``) checks only the kernel's own file (numba's docs, "Notes on
Caching": "changes in other files are not detected"), so a kernel calling a compiled helper
in another module — most call `bench.astro.compiled` — kept the helper's old machine code
after the helper was edited, and gave the old results without a word. Here the kernels of a
module are cached in a directory named by a hash of the module's source and of the sources
of every module of its package it imports, directly or through others: an edit of any of
them compiles them afresh at the next run (~40 s for a whole closed-loop run's kernels), an
edit elsewhere does not. The module's directories for earlier sources are removed.

The directories are under ``$NUMBA_CACHE_DIR`` if set, else ``<package>/__pycache__/numba``
(``~/.cache/prox1-bench/numba`` if that cannot be written).
Imports are read from the source text (lines starting ``from X import`` / ``import X``,
inside functions too); a line that only looks like one (in a docstring) can add a source to
the hash, never drop one.
"""

import hashlib
import os
import shutil
from functools import cache
from pathlib import Path

import numba

PACKAGE_DIR = Path(__file__).resolve().parent


def njit(**options):
    """``numba.njit(**options)``; with ``cache=True`` the cache is the module's keyed one
    (`cache_dir`). Used as ``@njit(cache=True)``, like numba's."""
    if not options.get("cache"):
        return numba.njit(**options)

    def decorate(func):
        if not os.path.isfile(func.__code__.co_filename):  # a notebook cell: numba's own way
            return numba.njit(**options)(func)
        saved = numba.config.CACHE_DIR  # read when the dispatcher's cache is set up
        numba.config.CACHE_DIR = str(cache_dir(func.__code__.co_filename))
        try:
            return numba.njit(**options)(func)
        finally:
            numba.config.CACHE_DIR = saved

    return decorate


@cache
def cache_dir(py_file: str) -> Path:
    """The cache directory of the kernels in ``py_file``: ``<base>/<module>-<path hash>-<source
    hash>``, made (and the module's others, for earlier sources, removed) at first use. The
    base is ``$NUMBA_CACHE_DIR``, else the package's ``__pycache__/numba``, or where that
    cannot be written (an installed package) ``~/.cache/prox1-bench/numba``."""
    path = Path(py_file).resolve()
    prefix = f"{path.stem}-{hashlib.sha1(str(path).encode()).hexdigest()[:8]}-"
    name = prefix + source_key(path)[:16]
    env = os.environ.get("NUMBA_CACHE_DIR")
    bases = [Path(env)] if env else [PACKAGE_DIR / "__pycache__" / "numba",
                                     Path.home() / ".cache" / "prox1-bench" / "numba"]
    for base in bases:
        here = base / name
        try:
            if not here.exists():
                for old in base.glob(prefix + "*"):
                    if old != here:  # made meanwhile by another process of the same sources
                        shutil.rmtree(old, ignore_errors=True)
                here.mkdir(parents=True, exist_ok=True)
            return here
        except OSError:
            continue
    return here  # none writable: numba finds no cache there and compiles in each process


def source_key(path: Path) -> str:
    """SHA-256 over the module's source and those of the package modules it imports,
    transitively (`imported_files`), in a fixed order."""
    h = hashlib.sha256()
    for p in sorted(imported_files(path)):
        h.update(str(p).encode() + b"\0" + _digest(p))
    return h.hexdigest()


@cache
def _digest(path: Path) -> bytes:
    return hashlib.sha256(path.read_bytes()).digest()


def imported_files(path: Path) -> set[Path]:
    """``path`` and every source file of its package (or of the bench) it imports, directly
    or through others."""
    seen, todo = set(), [path.resolve()]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(_imports_of(p))
    return seen


@cache
def _imports_of(path: Path) -> tuple[Path, ...]:
    """The source files of the bench's modules, and of those of the package holding
    ``path``, that the imports in ``path`` name (`_roots`; relative imports resolved against
    the file's package)."""
    roots, names, package = _roots(path)
    found = []
    for statement in _import_statements(path.read_text(encoding="utf-8")):
        words = statement.replace(",", " ").replace("(", " ").replace(")", " ").split()
        if len(words) < 2:
            continue
        if words[0] == "from" and words[1].startswith("."):  # from .m import a / from .. import b
            dots = len(words[1]) - len(words[1].lstrip("."))
            base = package[:len(package) - dots + 1] if dots <= len(package) else None
            if not base:
                continue
            words[1] = ".".join(base + [words[1][dots:]] * bool(words[1][dots:]))
        if words[1].split(".")[0] not in names:
            continue
        if words[0] == "from":  # from M import a, b [as c]: M, and a and b if submodules
            found += _module_files(words[1], roots)
            for name in words[3:]:
                if name != "as":
                    found += _module_files(f"{words[1]}.{name}", roots)
        else:  # import M[.N] [as x], ...: M.N and its packages
            for name in words[1:]:
                if name != "as":
                    parts = name.split(".")
                    for i in range(1, len(parts) + 1):
                        found += _module_files(".".join(parts[:i]), roots)
    return tuple(found)


def _import_statements(text: str):
    """The import statements in the text, each on one line (comments dropped, parentheses
    and backslashes joined)."""
    lines = iter(text.splitlines())
    for line in lines:
        s = line.split("#")[0].strip()
        if not (s.startswith("from ") or s.startswith("import ")):
            continue
        while s.endswith("\\") or ("(" in s and ")" not in s):
            s = s.rstrip("\\") + " " + next(lines, ")").split("#")[0].strip()
        yield s


def _roots(path: Path) -> tuple[tuple[Path, ...], set[str], list[str]]:
    """Where the imports of ``path`` are looked for, the top-level names followed, and the
    file's package as a list of names: the directory holding its outermost package and
    that package's name (none if it is in none), and the bench's."""
    top, package = path.parent, []
    while (top / "__init__.py").exists():
        top, package = top.parent, [top.name] + package
    roots = (top, PACKAGE_DIR.parent) if package else (PACKAGE_DIR.parent,)
    return tuple(dict.fromkeys(roots)), {PACKAGE_DIR.name, *package[:1]}, package


@cache
def _module_files(dotted: str, roots: tuple[Path, ...]) -> tuple[Path, ...]:
    """The source file of module ``dotted`` under one of the roots, if any."""
    rel = dotted.replace(".", os.sep)
    for root in roots:
        for p in (root / (rel + ".py"), root / rel / "__init__.py"):
            if p.is_file():
                return (p,)
    return ()
