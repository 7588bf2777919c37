experiment: humanoid
seed: 0
trials: 10
source:
  domain: acrobot
  domain_options:
    integrator: euler4
    start: rest
    max_steps: 20000
  episodes: 10000
  learner:
    algorithm: q_learning
    alpha: 0.2
    gamma: 1.0
    epsilon: 0.0
  tile_coding:
    num_tilings: 1
    memory_size: 65536
    num_actions: 3
    tile_widths:
    - 1.0471975511965976
    - 1.0471975511965976
    - 4.1887902047863905
    - 9.42477796076938
  case_trial: -1
casebase:
  num_cases: 500
  construction: non_worst
  best_q_variant: paper
  similarity: gaussian
  scope:
  - 0.349
  - 0.349
  - .inf
  - .inf
  threshold: 0.5
mapping:
  learning_rate: 0.9
  bias: -0.01
  iterations: 20000
  activation: code
  parallel: 50
  source_consequences:
  - 3
  target_consequences:
  - 2
  after_reset: start
target:
  domain: humanoid
  domain_options:
    legs: merged
    after_goal: restart
    after_fall: restart
    start_outside_goal: false
    goal: com
  episodes: 400
  restart_return: episode
  learner:
    algorithm: q_learning
    alpha: 0.25
    gamma: 0.9
    epsilon: 0.1
  tile_coding:
    num_tilings: 1
    memory_size: 262144
    num_actions: 7
    tile_widths:
    - 0.0436
    - 0.0436
    - 0.0436
    - 0.0436
    - 0.25
  projections:
  - - 0
    - 1
    - 3
    - 4
  action_projection:
  - 0
  - 0
  - -1
  - -1
  - -1
  - -1
  - 0
  schedule:
    xi: 1.0
    xi_decay: 1.0
    eta: 1.0
    eta_decay: 1.0
    cutoff_episode: null
    kill_switch_bad_episodes: null
    bad_return: -6000
schedules:
  paper: {}
  adaptive:
    credit: deviation
    deviation: 0.1
    credit_rate: 0.01
    credit_tolerance: 1.0
algorithms:
  Q-learning:
    heuristic:
      type: none
  HAQL:
    heuristic:
      type: hand_coded
      rules: humanoid_lean
      kind: advantage
  L3-Q:
    heuristic:
      type: cases
baseline: Q-learning
metrics:
  curve: goals
  asymptote_window: 50
  smoothing_window: 10
  thresholds: []
  confidence: 0.99
  significance_window: 25
