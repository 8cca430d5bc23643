"""ippbench's Hydra configs, installed as the package-data package ``ippbench.conf``.

No code: this file only makes the folder a regular package, so that
:func:`ippbench.resources.conf_dir` finds it in an installed wheel and, through the
editable install's finder, in the source tree alike. Hydra skips it when listing configs.
"""
