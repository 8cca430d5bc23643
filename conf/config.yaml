# ippbench run: defaults. Override anything on the command line, e.g.
#   ippbench run planner=coverage mission=discrete protocol=varying n_missions=20 seed=1
defaults:
  - run_schema
  - planner: greedy
  - formulation: ours
  - mission: continuous
  - protocol: static
  - override hydra/help: ippbench_run  # ippbench run --help (ippbench.shell)
  - override hydra/hydra_logging: ippbench  # Hydra's own lines, on stderr too
  - override hydra/job_logging: ippbench  # library messages on stderr (ippbench.shell)
  - _self_

n_missions: 100
seed: 0
results_dir: results
progress: true

# The run directory is derived from the config (an 8-hex digest of everything that changes
# results, n_missions excluded), never from the clock: re-running a config resumes it, and
# raising n_missions extends it. Set hydra.run.dir=... to choose one yourself.
hydra:
  run:
    dir: ${results_dir}/${mission.name}-${protocol.name}/${planner.name}-${formulation.name}/seed${seed}-${ippbench_hash:}
  sweep:
    dir: ${results_dir}
    subdir: ${mission.name}-${protocol.name}/${planner.name}-${formulation.name}/seed${seed}-${ippbench_hash:}
  output_subdir: null
  job:
    chdir: false
