"""The strict planner registry.

Planners are named by lazy ``"module:Class"`` entry points, so listing them imports
nothing heavy (``import ippbench`` never imports torch). Built-in planners and third-party
planners are registered the same way: through the entry-point group ``ippbench.planners``
(see ``pyproject.toml``); code may also call :func:`register` directly. Registering a name
twice raises; an unknown name raises with the known names and the closest match.

:meth:`PlannerRegistry.identity` answers what a planner's results follow (distribution,
version, code digest) as plain values for :mod:`ippbench.identity`, which imports no
planner code.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, entry_points, packages_distributions
from importlib.metadata import version as distribution_version

from ippbench.codedigest import planner_code_sha256
from ippbench.errors import IppbenchError, unknown_name_error
from ippbench.identity import PlannerIdentity

ENTRY_POINT_GROUP = "ippbench.planners"


@dataclass(frozen=True)
class PlannerEntry:
    """A registered planner: its name, lazy ``module:Class`` target, where it came from and
    (for an entry point) the ``(name, version)`` of the distribution that declared it."""

    name: str
    target: str | type
    source: str
    distribution: tuple[str, str] | None = None

    def load(self) -> type:
        if not isinstance(self.target, str):
            return self.target
        module, _, attr = self.target.partition(":")
        try:
            obj = importlib.import_module(module)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as exc:
            raise IppbenchError(f"planner {self.name!r} ({self.target}, from {self.source}) "
                                f"cannot be loaded: {exc}") from exc
        return obj


class PlannerRegistry:
    """Name -> planner class, filled from entry points on first use."""

    def __init__(self, group: str | None = ENTRY_POINT_GROUP) -> None:
        self._entries: dict[str, PlannerEntry] = {}
        self._group = group
        self._loaded_entry_points = group is None

    def _ensure_entry_points(self) -> None:
        """Read every entry point of the group, then register them all at once.

        Every name conflict (between entry points, or with a :func:`register` call) is
        reported in one error, and the registry then stays unloaded, so every later call
        raises the same error instead of answering from a partial list.
        """
        if self._loaded_entry_points:
            return
        found: dict[str, PlannerEntry] = {}
        conflicts: list[str] = []
        for ep in entry_points(group=self._group):
            dist = ep.dist.name if ep.dist is not None else "unknown distribution"
            new = PlannerEntry(ep.name, ep.value, f"entry point of {dist}",
                               None if ep.dist is None
                               else (ep.dist.name, getattr(ep.dist, "version", "")))
            old = found.get(ep.name) or self._entries.get(ep.name)
            if old is not None:
                conflicts.append(f"{ep.name!r}: {old.target} ({old.source}) and {new.target} "
                                 f"({new.source})")
                continue
            found[ep.name] = new
        if conflicts:
            raise IppbenchError(f"planner names registered twice: {'; '.join(conflicts)}; "
                                "uninstall or rename one of each pair")
        self._entries.update(found)
        self._loaded_entry_points = True

    def register(self, name: str, target: str | type, *, source: str = "register()") -> None:
        """Register ``target`` (a class or ``"module:Class"``) under ``name``.

        Raises:
            IppbenchError: If ``name`` is already registered.
        """
        if name in self._entries:
            old = self._entries[name]
            raise IppbenchError(f"planner name {name!r} is registered twice: {old.target} "
                                f"({old.source}) and {target} ({source})")
        self._entries[name] = PlannerEntry(name, target, source)

    def names(self) -> list[str]:
        self._ensure_entry_points()
        return sorted(self._entries)

    def entry(self, name: str) -> PlannerEntry:
        self._ensure_entry_points()
        if name not in self._entries:
            raise unknown_name_error("planner", name, self._entries)
        return self._entries[name]

    def get(self, name: str) -> type:
        """The planner class registered as ``name``."""
        cls = self.entry(name).load()
        if getattr(cls, "name", None) != name:
            raise IppbenchError(f"planner class {cls!r} registered as {name!r} declares "
                                f"name={getattr(cls, 'name', None)!r}")
        return cls

    def make(self, name: str, **params):
        """Instantiate planner ``name`` with hyperparameters ``params``."""
        return self.get(name)(**params)

    def distributions(self) -> dict[str, str]:
        """Name -> version of every distribution that registered planners through the entry
        points (the built-in ``ippbench`` and each installed plugin), as provenance records
        them."""
        self._ensure_entry_points()
        return dict(sorted({e.distribution for e in self._entries.values()
                            if e.distribution is not None}))

    def identity(self, name: str) -> PlannerIdentity:
        """The code identity of planner ``name``: its id, the distribution (and version)
        that provides it and the digest of its source
        (:func:`ippbench.codedigest.planner_code_sha256`).

        The distribution is the one whose entry point registered the planner; for a class
        passed to :func:`register`, the installed distribution providing its top-level
        package, if any (``""`` for code on ``sys.path`` only).

        Raises:
            IppbenchError: Unknown or unloadable planner.
        """
        cls = self.get(name)
        dist = self.entry(name).distribution or _distribution_of(cls.__module__)
        return PlannerIdentity(id=f"{cls.name}-v{cls.version}", distribution=dist[0],
                               distribution_version=dist[1],
                               code_sha256=planner_code_sha256(cls.__module__))


@lru_cache(maxsize=1)
def _top_level_distributions() -> dict[str, list[str]]:
    return packages_distributions()  # scans every installed distribution: once per process


def _distribution_of(module: str) -> tuple[str, str]:
    """``(name, version)`` of the installed distribution providing ``module``'s top-level
    package; ``("", "")`` for none."""
    names = _top_level_distributions().get(module.split(".")[0]) or []
    for name in names:
        try:
            return name, distribution_version(name)
        except PackageNotFoundError:
            continue
    return "", ""


#: The process-wide registry used by the CLI.
registry = PlannerRegistry()
register = registry.register
make_planner = registry.make
planner_class = registry.get
planner_names = registry.names
