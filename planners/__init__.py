"""Built-in planners. Each module defines one planner; they are registered through the
``ippbench.planners`` entry-point group in ``pyproject.toml`` like any third-party one."""
