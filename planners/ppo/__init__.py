"""PPO training of the learned planners (``rl_ours``, ``rl_base_c``, ``rl_base_d``).

* :mod:`ippbench.planners.ppo.network`: IMPALA-CNN features extractor and the inference policy.
* :mod:`ippbench.planners.ppo.checkpoint`: the ``ippbench-policy-v1`` checkpoint format.
* :mod:`ippbench.planners.ppo.train`: :class:`TrainConfig` and :func:`train`.
* :mod:`ippbench.planners.ppo.cli`: ``ippbench train`` (a Hydra app).

Importing this package imports nothing heavy; torch and Stable-Baselines3 load with the
submodules that need them.
"""
