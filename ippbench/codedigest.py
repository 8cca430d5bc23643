"""A digest of the source code that defines a planner, part of its results' identity.

What is hashed: the file of the module that defines the planner class, plus every module of
the same *scope* that it imports, transitively, found by reading the ``import`` statements
of each file (:mod:`ast`, function-level imports included; nothing is executed). The scope
is the planner's top-level package (``my_package`` for ``my_package.planners``), except
for the planners shipped in ippbench, whose scope is ``ippbench.planners`` (the folder
``planners/``).

Why this and not a digest of a whole distribution or of the git commit:

* Editing the planner's module, or a helper module of its own package that it imports,
  changes the digest, so the run recomputes into a new directory.
* Editing anything else (another planner, the harness, the docs) does not: the run
  directories of the built-in planners are not all renamed by every commit. The harness's
  own version joins the identity through the distribution version instead.
* It reads the installed files wherever the import system finds them (a source checkout,
  an editable install, a wheel installed into ``site-packages``), so it works the same for
  a third-party distribution; it costs one :mod:`ast` parse per file, cached per file
  version (path, modification time, size).

What it cannot see: code imported dynamically (``importlib.import_module(name)`` with a
computed name) and modules outside the scope (numpy, the harness): bump the planner's
``version`` when such a change alters its results. A class defined where no source file
exists (``python -c``) hashes no file, so its identity follows only its id, distribution
and parameters.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import sys
from functools import lru_cache
from pathlib import Path

from ippbench.digest import sha256_file


def scope_of(module: str) -> str:
    """The package whose modules count as the planner's code (see the module docstring)."""
    top = module.split(".")[0]
    own = __name__.split(".")[0]  # the harness's own top-level package
    return f"{own}.planners" if top == own else top


def _module_file(name: str, scope: str) -> str | None:
    """The source file of module ``name`` of package ``scope``, found on disk without
    importing anything (``None``: no such module, e.g. ``from pkg.mod import function``
    names a function, or a module defined in memory).

    The scope's own module is imported already (it holds the planner class), so its
    ``__file__`` / ``__path__`` say where its files are; submodules are looked up below
    that, as the import system would find them, but nothing is executed (importing a
    helper could load torch).
    """
    mod = sys.modules.get(name)
    path = getattr(mod, "__file__", None) if mod is not None else None
    if path is None and name != scope:
        root = sys.modules.get(scope)
        dirs = [Path(p) for p in getattr(root, "__path__", None) or ()]
        parts = name[len(scope) + 1:].split(".")
        for part in parts[:-1]:
            dirs = [d / part for d in dirs if (d / part).is_dir()]
        for d in dirs:
            for candidate in (d / f"{parts[-1]}.py", d / parts[-1] / "__init__.py"):
                if candidate.is_file():
                    path = str(candidate)
                    break
            if path is not None:
                break
    return str(Path(path).resolve()) if path and Path(path).is_file() else None


@lru_cache(maxsize=512)
def _file_facts(path: str, mtime_ns: int, size: int) -> tuple[str, tuple[tuple[int, str], ...]]:
    """``(sha256, imports)`` of one file version; imports as ``(level, name)`` pairs
    (``level`` > 0: relative), ``from a import b`` giving both ``a`` and ``a.b``."""
    del mtime_ns, size  # part of the cache key only
    sha = sha256_file(path)
    if not path.endswith(".py"):
        return sha, ()
    try:
        tree = ast.parse(Path(path).read_bytes(), filename=path)
    except (SyntaxError, ValueError):
        return sha, ()
    names: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [(0, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            names.append((node.level, base))
            names += [(node.level, f"{base}.{a.name}" if base else a.name)
                      for a in node.names if a.name != "*"]
    return sha, tuple(names)


def _facts(path: str) -> tuple[str, tuple[tuple[int, str], ...]]:
    st = Path(path).stat()
    return _file_facts(path, st.st_mtime_ns, st.st_size)


def _absolute(level: int, name: str, module: str, is_package: bool) -> str:
    """``name`` imported with ``level`` leading dots from ``module``, made absolute."""
    if level == 0:
        return name
    parts = module.split(".") if is_package else module.split(".")[:-1]
    base = parts[:len(parts) - (level - 1)]
    return ".".join([*base, name] if name else base)


def module_files(module: str, scope: str | None = None) -> dict[str, str]:
    """Module name -> source file of ``module`` and the modules of ``scope`` (default:
    :func:`scope_of`) it imports, transitively (``from pkg import mod`` counts ``pkg``'s
    ``__init__.py`` too: it runs first). Imports ``module`` if it is not loaded yet.

    Raises:
        ImportError: If ``module`` cannot be imported.
    """
    scope = scope_of(module) if scope is None else scope
    if module not in sys.modules:  # the planner's own module (which defines its class)
        importlib.import_module(module)
    found: dict[str, str] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        if name in found:
            continue
        path = _module_file(name, scope)
        if path is None:
            continue
        found[name] = path
        is_package = Path(path).name == "__init__.py"
        for level, imported in _facts(path)[1]:
            full = _absolute(level, imported, name, is_package)
            if (full == scope or full.startswith(scope + ".")) and full not in found:
                todo.append(full)
    return found


def planner_code_sha256(module: str, scope: str | None = None) -> str:
    """Hex SHA-256 over the files of :func:`module_files` (each file's module name and the
    SHA-256 of its bytes, sorted by name).

    Args:
        module: The module defining the planner class (``cls.__module__``).
        scope: The package whose modules count (default: :func:`scope_of`).
    """
    h = hashlib.sha256()
    for name, path in sorted(module_files(module, scope).items()):
        h.update(f"{name}\0{_facts(path)[0]}\n".encode())
    return h.hexdigest()
