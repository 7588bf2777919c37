# `make demo`: the three stages through the node graph on a small default.
base: mountain_car.yaml
trials: 5
source:
  episodes: 200                 # as the paper; fewer leave a weak case base
  case_trial: 0                 # with 5 trials at seed 0, the last trial's values pin 2 of 5 3D cars
                                # (a negative transfer the kill switch undoes only after 100 episodes)
target: {episodes: 100}
algorithms:                     # L3 through the graph; the no-transfer baselines in-process
  SARSA(λ): {backend: inprocess}
  HA-SARSA(λ): {backend: inprocess}
recording:
  service_introspection: contents   # off | metadata | contents: service request/response events in the bag
