"""Where ippbench's data files are: configs, the paper's reference numbers, shipped policies.

Every data file is package data, found through :mod:`importlib.resources` by the package
that holds it, never through the working directory or a path relative to this file: the
repository's folders ``conf/``, ``paper_tables/`` and ``planners/`` are installed as the
packages ``ippbench.conf``, ``ippbench.paper_tables`` and ``ippbench.planners``
(``pyproject.toml``), so the same call finds them in an installed wheel and, through the
editable install's finder, in the source tree.

Hydra, ``torch.load`` and ``glob`` need real directories, so a package installed in a form
that has none (a zip archive) is refused with one error instead of being extracted.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ippbench.errors import IppbenchError


def package_path(package: str, *parts: str) -> Path:
    """The file-system path of ``parts`` inside the installed package ``package``.

    Args:
        package: A dotted package name, e.g. ``"ippbench.conf"``.
        parts: Path components below the package folder (none: the folder itself).

    Returns:
        The path; it need not exist (callers report a missing file in their own terms).

    Raises:
        IppbenchError: If ``package`` cannot be imported or is not a folder on disk.
    """
    try:
        root = resources.files(package)
    except ModuleNotFoundError as exc:
        raise IppbenchError(f"package {package!r} of ippbench is not installed ({exc}); "
                            "reinstall ippbench (pip install ippbench, or pip install -e . "
                            "in its source tree)") from None
    if not isinstance(root, Path):
        raise IppbenchError(f"package {package!r} is installed as {root!r}, not as a folder; "
                            "install ippbench unzipped (pip install)")
    return root.joinpath(*parts)


def conf_dir() -> Path:
    """The folder of the Hydra configs (``conf/`` of the source tree, ``ippbench.conf``)."""
    return package_path("ippbench.conf")


def paper_reference_csv() -> Path:
    """The paper's reference numbers (``paper_tables/paper_reference.csv``)."""
    return package_path("ippbench.paper_tables", "paper_reference.csv")


def source_root() -> Path | None:
    """The repository folder ippbench runs from, or ``None`` for an installed copy.

    Provenance records the source tree's git commit only when there is one: an installed
    copy lives in ``site-packages``, and that folder may itself sit inside some other git
    checkout (a ``.venv`` in a repository) whose commit says nothing about this code.
    """
    root = Path(__file__).resolve().parents[1]
    if (root / "pyproject.toml").is_file() and (root / "ippbench" / "__init__.py").is_file():
        return root
    return None
