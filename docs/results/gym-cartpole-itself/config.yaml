experiment: gym_cartpole_itself
seed: 0
trials: 10
source:
  domain: gym:CartPole-v1
  domain_options:
    state_names:
    - x
    - x_dot
    - theta
    - theta_dot
    action_names:
    - push_left
    - push_right
    state_low:
    - -2.4
    - -3.0
    - -0.21
    - -3.5
    state_high:
    - 2.4
    - 3.0
    - 0.21
    - 3.5
  episodes: 300
  learner:
    algorithm: sarsa_lambda
    alpha: 0.5
    lambda: 0.9
    gamma: 0.99
    epsilon: 0.05
  tile_coding:
    num_tilings: 8
    memory_size: 65536
    num_actions: 2
    tiles_per_dimension: 6
  case_trial: -1
casebase:
  num_cases: 500
  construction: argmax
  best_q_variant: paper
  similarity: gaussian
  scope:
  - 0.8
  - 1.0
  - 0.07
  - 1.1667
  threshold: 0.5
mapping:
  learning_rate: 0.9
  bias: -0.01
  iterations: 100000
  activation: code
  parallel: 100
  source_consequences:
  - 1
  target_consequences:
  - 1
  after_reset: start
target:
  domain: gym:CartPole-v1
  domain_options:
    state_names:
    - x
    - x_dot
    - theta
    - theta_dot
    action_names:
    - push_left
    - push_right
    state_low:
    - -2.4
    - -3.0
    - -0.21
    - -3.5
    state_high:
    - 2.4
    - 3.0
    - 0.21
    - 3.5
  episodes: 300
  learner:
    algorithm: sarsa_lambda
    alpha: 0.5
    lambda: 0.9
    gamma: 0.99
    epsilon: 0.05
  tile_coding:
    num_tilings: 8
    memory_size: 65536
    num_actions: 2
    tiles_per_dimension: 6
  projections:
  - - 0
    - 1
    - 2
    - 3
  schedule:
    xi: 1.0
    xi_decay: 1.0
    eta: 1.0
    eta_decay: 1.0
    cutoff_episode: null
    kill_switch_bad_episodes: null
    bad_return: 0
algorithms:
  SARSA(λ):
    heuristic:
      type: none
  L3-SARSA(λ):
    heuristic:
      type: cases
  L3-SARSA(λ)[values]:
    heuristic:
      type: cases
      use: values
  L3-SARSA(λ)[values,scope]:
    heuristic:
      type: cases
      use: values
      value_reach: scope
baseline: SARSA(λ)
metrics:
  asymptote_window: 50
  smoothing_window: 10
  thresholds:
  - 100
  - 200
  - 400
  - 475
  confidence: 0.99
  significance_window: 25
