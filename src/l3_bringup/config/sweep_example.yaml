# `l3 sweep sweep_example.yaml [--ray local]`: trace decay and seeds, SARSA(λ) vs L3-SARSA(λ),
# small size (10 trials x 200 target episodes) so it runs in minutes on 2 cores.
sweep: lambda_and_seeds
experiment: mountain_car
overrides: {trials: 10, target: {episodes: 200}}
grid:
  seed: [0, 1]
  target.learner.lambda: [0.9, 0.95]
  algorithms: [[SARSA(λ), L3-SARSA(λ)]]
