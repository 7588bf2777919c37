# A task transferred to itself: gymnasium's CartPole-v1 as source and target, as gymnasium
# registers it (+1 a step, episodes of at most 500 steps, pushes left and right). The source
# learns it; the target learners start from nothing (SARSA(lambda)), from the paper's heuristic
# (L3-SARSA(lambda)) and from case-seeded values (L3-SARSA(lambda)[values]; [values,scope] reads
# the cases' returns only within the retrieval's threshold). Nothing here comes
# from the paper: a check that transfer between identical tasks helps and never ends behind.
# `l3 run gym_cartpole_itself`; docs/gymnasium.md.
experiment: gym_cartpole_itself
seed: 0
trials: 10

source:                         # Stage 1: CartPole-v1 with SARSA(lambda)
  domain: gym:CartPole-v1
  domain_options:               # names for the case base; bounds for the tiles and the case states
    state_names: [x, x_dot, theta, theta_dot]   # (gymnasium's x_dot and theta_dot are unbounded)
    action_names: [push_left, push_right]
    state_low: [-2.4, -3.0, -0.21, -3.5]
    state_high: [2.4, 3.0, 0.21, 3.5]
  episodes: 300
  # epsilon 0.05: with 0.01, half the source trials settled on one push (about 10 steps an
  # episode: greedy on values that start at 0 below every return); with 0.05 each learned it
  learner: {algorithm: sarsa_lambda, alpha: 0.5, lambda: 0.9, gamma: 0.99, epsilon: 0.05}
  tile_coding: {num_tilings: 8, memory_size: 65536, num_actions: 2, tiles_per_dimension: 6}
  case_trial: -1

casebase:
  num_cases: 500
  construction: argmax
  best_q_variant: paper
  # Eq. 14's Gaussian similarity with a scope radius per variable (the four have unlike units):
  # one tile width of each (the box over 6 tiles), a case answering at similarity >= 0.5
  similarity: gaussian
  scope: [0.8, 1.0, 0.07, 1.1667]
  threshold: 0.5

mapping:                        # Stage 2: Hebbian mapping CartPole -> CartPole
  learning_rate: 0.9
  bias: -0.01                   # one rule for every experiment (Experiment 1's value)
  iterations: 100000
  activation: code
  parallel: 100
  source_consequences: [1]      # x_dot: what a push changes first
  target_consequences: [1]
  after_reset: start

target:                         # Stage 3: CartPole-v1 again, learned from scratch or with transfer
  domain: gym:CartPole-v1
  domain_options:
    state_names: [x, x_dot, theta, theta_dot]
    action_names: [push_left, push_right]
    state_low: [-2.4, -3.0, -0.21, -3.5]
    state_high: [2.4, 3.0, 0.21, 3.5]
  episodes: 300
  learner: {algorithm: sarsa_lambda, alpha: 0.5, lambda: 0.9, gamma: 0.99, epsilon: 0.05}   # as the source
  tile_coding: {num_tilings: 8, memory_size: 65536, num_actions: 2, tiles_per_dimension: 6}
  projections: [[0, 1, 2, 3]]   # the identity: the same task
  schedule:
    xi: 1.0
    xi_decay: 1.0
    eta: 1.0
    eta_decay: 1.0
    cutoff_episode: null
    kill_switch_bad_episodes: null
    bad_return: 0

algorithms:
  SARSA(λ): {heuristic: {type: none}}
  L3-SARSA(λ): {heuristic: {type: cases}}
  L3-SARSA(λ)[values]: {heuristic: {type: cases, use: values}}
  L3-SARSA(λ)[values,scope]: {heuristic: {type: cases, use: values, value_reach: scope}}

baseline: SARSA(λ)
metrics:
  asymptote_window: 50
  smoothing_window: 10
  thresholds: [100, 200, 400, 475]
  confidence: 0.99
  significance_window: 25
