# A planner variant is a config, not a subclass: greedy ranking actions by raw reward
# instead of reward per second of flight. Run it with `ippbench run planner=greedy_raw`; its
# rows carry the label below, so tables keep it apart from the default greedy.
defaults:
  - greedy
  - _self_

label: greedy-raw
params:
  per_cost: false
