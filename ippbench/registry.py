"""The strict planner registry.

Planners are named by lazy ``"module:Class"`` entry points, so listing them imports
nothing heavy (``import ippbench`` never imports torch). Built-in planners and third-party
planners are registered the same way: through the entry-point group ``ippbench.planners``
(see ``pyproject.toml``); code may also call :func:`register` directly. Registering a name
twice raises; an unknown name raises with the known names and the closest match.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points

from ippbench.errors import IppbenchError, unknown_name_error

ENTRY_POINT_GROUP = "ippbench.planners"


@dataclass(frozen=True)
class PlannerEntry:
    """A registered planner: its name, lazy ``module:Class`` target and where it came from."""

    name: str
    target: str | type
    source: str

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
            new = PlannerEntry(ep.name, ep.value, f"entry point of {dist}")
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


#: The process-wide registry used by the CLI.
registry = PlannerRegistry()
register = registry.register
make_planner = registry.make
planner_class = registry.get
planner_names = registry.names
