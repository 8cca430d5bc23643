"""``ippbench new-planner NAME DIR``: write a planner plugin package to start from.

The package (``docs/planners.md`` explains every part) holds a planner that passes the
conformance suite as written: a one-step look-ahead on the formulation's reward per second
of flight, with an ``epsilon`` share of random valid moves drawn from the planner's own
stream; its ``pyproject.toml`` with the build system and the ``ippbench.planners`` entry
point; a pytest module inheriting :class:`ippbench.testing.PlannerConformance`; a README.
"""

from __future__ import annotations

import keyword
import re
import sys
from pathlib import Path
from typing import NoReturn

from ippbench.errors import IppbenchError, io_error
from ippbench.shell import command_parser

USAGE = "ippbench new-planner NAME DIR"
#: A planner name: a lower-case Python identifier, short (it names the registry entry, the
#: import package and the results folders).
NAME_RE = re.compile(r"[a-z][a-z0-9_]{0,39}")

PYPROJECT = '''\
[build-system]
requires = ["setuptools>=68"]
build-backend = "setuptools.build_meta"

[project]
name = "{dist}"
version = "0.1.0"
description = "The {name} planner for ippbench"
requires-python = ">=3.11"
dependencies = ["ippbench", "numpy"]

# ippbench finds planners through this entry point group: NAME = "module:Class"
[project.entry-points."ippbench.planners"]
{name} = "{name}.planner:{cls}"

[tool.setuptools]
packages = ["{name}"]
'''

PLANNER = '''\
"""The {name} planner: a one-step look-ahead, with random exploration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippbench.errors import check_range
from ippbench.planner import Planner, first_best, one_step_scores


class {cls}(Planner):
    """Fly the valid move of the highest formulation reward per second of flight; with
    probability ``epsilon`` a random valid move instead (drawn from ``self.rng``)."""

    name = "{name}"
    #: Bump whenever a change of this code changes what the planner does.
    version = 1
    #: ``plan`` draws from the planner stream (``self.rng``) when ``epsilon > 0``.
    stochastic = True

    @dataclass
    class Params:
        """Hyperparameters (also the Hydra schema: ``planner.params.epsilon=0.1``)."""

        #: Share of steps that take a random valid move, in [0, 1].
        epsilon: float = 0.0

    def validate_params(self) -> None:
        check_range("planner.params.epsilon", self.params.epsilon, 0.0, 1.0)

    def plan(self, ctx) -> int:
        actions = np.flatnonzero(ctx.valid_mask)
        if self.params.epsilon and self.rng.random() < self.params.epsilon:
            return int(self.rng.choice(actions))
        scores = one_step_scores(ctx, self.formulation, actions)
        return int(actions[first_best(scores)])
'''

TEST = '''\
"""The planner contract, one pytest test per conformance check."""

from ippbench.testing import PlannerConformance


class Test{cls}(PlannerConformance):
    planner_name = "{name}"


class Test{cls}Exploring(PlannerConformance):
    planner_name = "{name}"
    planner_params = {{"epsilon": 0.5}}
'''

README = '''\
# {dist}

The `{name}` planner for [ippbench](https://github.com/) (written by
`ippbench new-planner {name} DIR`; the planner author's guide is ippbench's
`docs/planners.md`).

```bash
python -m pip install --no-deps --no-build-isolation .   # into ippbench's environment
ippbench planners                                       # lists {name}
python -m pytest tests                                  # the conformance suite
ippbench run planner={name} n_missions=2                # a first run
```

The planner is `{name}/planner.py`; bump its `version` whenever a change alters what it
does.
'''


def _fail(message: str) -> NoReturn:
    raise IppbenchError(f"new-planner: {message} (usage: {USAGE})")


def check_name(name: str) -> str:
    """``name`` if it can name a planner package, else a one-line :class:`IppbenchError`.

    Allowed: a lower-case Python identifier (``[a-z][a-z0-9_]*``, at most 40 characters),
    not a keyword, not a standard-library module (the package would shadow it), not
    ``ippbench``, and not the name of a planner already registered.
    """
    from ippbench.registry import registry

    if not NAME_RE.fullmatch(name):
        _fail(f"NAME {name!r} must be a lower-case Python identifier: a letter, then letters, "
              "digits or _ (at most 40), e.g. my_planner")
    if keyword.iskeyword(name) or name in sys.stdlib_module_names or name == "ippbench":
        _fail(f"NAME {name!r} is taken by Python (a keyword, a standard-library module or "
              "ippbench itself); choose another, e.g. my_planner")
    if name in registry.names():
        _fail(f"a planner named {name!r} is already registered ({registry.entry(name).source}); "
              "choose another name (ippbench planners lists them)")
    return name


def class_name(name: str) -> str:
    """The planner class of ``name``: ``fast`` -> ``FastPlanner``, ``my_planner`` ->
    ``MyPlanner`` (a trailing ``planner`` is not doubled)."""
    camel = "".join(part.capitalize() for part in name.split("_") if part)
    return camel if camel.endswith("Planner") else camel + "Planner"


def package_files(name: str) -> dict[str, str]:
    """The plugin package of planner ``name``: relative path -> text."""
    values = {"name": name, "cls": class_name(name),
              "dist": "ippbench-" + name.replace("_", "-")}
    return {"pyproject.toml": PYPROJECT.format(**values),
            f"{name}/__init__.py": f'"""The {name} planner for ippbench."""\n',
            f"{name}/planner.py": PLANNER.format(**values),
            f"tests/test_{name}.py": TEST.format(**values),
            "README.md": README.format(**values)}


def write_package(name: str, target: Path) -> list[Path]:
    """Write the package of :func:`package_files` into the folder ``target`` (created; it
    must not exist or be empty).

    Raises:
        IppbenchError: A bad ``name`` (:func:`check_name`), a ``target`` that is a file or a
            folder with something in it, or a folder that cannot be written.
    """
    check_name(name)
    target = Path(target)
    if target.exists() and not target.is_dir():
        _fail(f"DIR {str(target)!r} is a file; give a new or empty folder")
    if target.is_dir() and any(target.iterdir()):
        _fail(f"DIR {str(target)!r} is not empty; give a new or empty folder (nothing was "
              "written)")
    files = package_files(name)
    written = []
    try:
        for rel, text in files.items():
            path = target / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            written.append(path)
    except OSError as exc:
        raise io_error("cannot write the planner package", target, exc) from None
    return written


def new_planner(args: list[str]) -> None:
    """``ippbench new-planner NAME DIR``: write a planner plugin package into ``DIR``."""
    ap = command_parser("new-planner",
                        "write a planner plugin package (planner module, pyproject.toml "
                        "with the entry point, conformance test, README) into DIR; the guide "
                        "is docs/planners.md")
    ap.add_argument("name", metavar="NAME", help="the planner's name, e.g. my_planner")
    ap.add_argument("dir", metavar="DIR", type=Path, help="a new or empty folder")
    ns = ap.parse_args(args)
    for path in write_package(ns.name, ns.dir):
        print(path)
    print(f"next: python -m pip install --no-deps --no-build-isolation {ns.dir}; "
          f"ippbench run planner={ns.name} n_missions=2 (guide: docs/planners.md)",
          file=sys.stderr)
