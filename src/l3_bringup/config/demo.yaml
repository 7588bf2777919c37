# `make demo`: the three stages through the node graph on a small default.
base: mountain_car.yaml
trials: 5
source: {episodes: 200}           # as the paper; fewer leave a weak case base
target: {episodes: 100}
algorithms:                     # L3 through the graph; the no-transfer baselines in-process
  SARSA(λ): {backend: inprocess}
  HA-SARSA(λ): {backend: inprocess}
