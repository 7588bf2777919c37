experiment: mountain_car
seed: 0
trials: 30
source:
  domain: mountain_car_2d
  domain_options:
    thrust: 0.001
    position_max: 0.6
    start: fixed
    max_steps: 10000
    inelastic_walls: none
  episodes: 200
  learner:
    algorithm: sarsa_lambda
    alpha: 0.5
    lambda: 0.9
    gamma: 1.0
    epsilon: 0.0
  tile_coding:
    num_tilings: 10
    memory_size: 10000
    tile_widths:
    - 0.2125
    - 0.0175
    num_actions: 3
  case_trial: -1
casebase:
  num_cases: 500
  construction: argmax
  best_q_variant: paper
  similarity: manhattan
  threshold: 0.1
mapping:
  learning_rate: 0.9
  bias: -0.01
  iterations: 500000
  activation: code
  parallel: 1000
  source_consequences:
  - 1
  target_consequences:
  - 1
  - 3
  after_reset: pre_reset
target:
  domain: mountain_car_3d
  domain_options:
    thrust: 0.001
    start: fixed
    max_steps: 5000
    inelastic_walls: none
  episodes: 1000
  learner:
    algorithm: sarsa_lambda
    alpha: 0.2
    lambda: 0.95
    gamma: 1.0
    epsilon: 0.0
    initial_weight_noise: 0.0
  tile_coding:
    num_tilings: 16
    memory_size: 102400
    num_actions: 5
    tile_widths:
    - 0.2125
    - 0.0175
    - 0.2125
    - 0.0175
    input_order:
    - 0
    - 2
    - 1
    - 3
  projections:
  - - 0
    - 1
  - - 2
    - 3
  action_projection:
  - -1
  - 0
  - 0
  - 1
  - 1
  schedule:
    xi: 1.0
    xi_decay: 0.999999
    eta: 1.0
    eta_decay: 1.0
    cutoff_episode: null
    kill_switch_bad_episodes: 100
    bad_return: -4990
schedules:
  paper: {}
  xi_decay:
    xi_decay: 0.9999
    kill_switch_bad_episodes: null
  eta_decay:
    xi_decay: 1.0
    eta_decay: 0.99
    kill_switch_bad_episodes: null
  cutoff:
    xi_decay: 1.0
    cutoff_episode: 100
    kill_switch_bad_episodes: null
  adaptive:
    xi_decay: 1.0
    kill_switch_bad_episodes: null
    credit: deviation
    deviation: 0.1
    credit_rate: 0.01
    credit_tolerance: 1.0
  reuse:
    xi_decay: 1.0
    kill_switch_bad_episodes: null
    reuse: 1.0
    reuse_decay: 0.995
value_transfer:
  transitions: 2000
  degree: 5
  timrla_projections:
  - - 0
    - 1
  - - 2
    - 3
  master_weight: 1.0
  seed: 11
algorithms:
  SARSA(λ):
    heuristic:
      type: none
  L3-SARSA(λ):
    heuristic: &id003
      type: cases
    schedule: &id001
      preset: paper
    case_base: &id002
      construction: argmax
  TiMRLA:
    heuristic:
      type: none
    transfer: timrla
  MASTER:
    heuristic:
      type: none
    transfer: master
  L3-SARSA(λ) [auto]:
    heuristic:
      type: cases
      projections: auto
      action_projection: auto
    schedule: *id001
    case_base: *id002
  L3-SARSA(λ)[xi_decay,argmax]:
    heuristic: *id003
    schedule:
      preset: xi_decay
    case_base:
      construction: argmax
  L3-SARSA(λ)[xi_decay,non_worst]:
    heuristic: *id003
    schedule:
      preset: xi_decay
    case_base:
      construction: non_worst
  L3-SARSA(λ)[xi_decay,argmin]:
    heuristic: *id003
    schedule:
      preset: xi_decay
    case_base:
      construction: argmin
  L3-SARSA(λ)[eta_decay,argmax]:
    heuristic: *id003
    schedule:
      preset: eta_decay
    case_base:
      construction: argmax
  L3-SARSA(λ)[eta_decay,non_worst]:
    heuristic: *id003
    schedule:
      preset: eta_decay
    case_base:
      construction: non_worst
  L3-SARSA(λ)[eta_decay,argmin]:
    heuristic: *id003
    schedule:
      preset: eta_decay
    case_base:
      construction: argmin
  L3-SARSA(λ)[cutoff,argmax]:
    heuristic: *id003
    schedule:
      preset: cutoff
    case_base:
      construction: argmax
  L3-SARSA(λ)[cutoff,non_worst]:
    heuristic: *id003
    schedule:
      preset: cutoff
    case_base:
      construction: non_worst
  L3-SARSA(λ)[cutoff,argmin]:
    heuristic: *id003
    schedule:
      preset: cutoff
    case_base:
      construction: argmin
  L3-SARSA(λ)[adaptive,argmax]:
    heuristic: *id003
    schedule:
      preset: adaptive
    case_base:
      construction: argmax
  L3-SARSA(λ)[adaptive,non_worst]:
    heuristic: *id003
    schedule:
      preset: adaptive
    case_base:
      construction: non_worst
  L3-SARSA(λ)[adaptive,argmin]:
    heuristic: *id003
    schedule:
      preset: adaptive
    case_base:
      construction: argmin
  L3-SARSA(λ)[reuse,argmax]:
    heuristic: *id003
    schedule:
      preset: reuse
    case_base:
      construction: argmax
  L3-SARSA(λ)[reuse,non_worst]:
    heuristic: *id003
    schedule:
      preset: reuse
    case_base:
      construction: non_worst
  L3-SARSA(λ)[reuse,argmin]:
    heuristic: *id003
    schedule:
      preset: reuse
    case_base:
      construction: argmin
  L3-SARSA(λ)[both,xi_decay,argmax]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: xi_decay
    case_base:
      construction: argmax
  L3-SARSA(λ)[both,xi_decay,non_worst]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: xi_decay
    case_base:
      construction: non_worst
  L3-SARSA(λ)[both,xi_decay,argmin]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: xi_decay
    case_base:
      construction: argmin
  L3-SARSA(λ)[both,eta_decay,argmax]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: eta_decay
    case_base:
      construction: argmax
  L3-SARSA(λ)[both,eta_decay,non_worst]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: eta_decay
    case_base:
      construction: non_worst
  L3-SARSA(λ)[both,eta_decay,argmin]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: eta_decay
    case_base:
      construction: argmin
  L3-SARSA(λ)[both,cutoff,argmax]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: cutoff
    case_base:
      construction: argmax
  L3-SARSA(λ)[both,cutoff,non_worst]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: cutoff
    case_base:
      construction: non_worst
  L3-SARSA(λ)[both,cutoff,argmin]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: cutoff
    case_base:
      construction: argmin
  L3-SARSA(λ)[both,adaptive,argmax]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: adaptive
    case_base:
      construction: argmax
  L3-SARSA(λ)[both,adaptive,non_worst]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: adaptive
    case_base:
      construction: non_worst
  L3-SARSA(λ)[both,adaptive,argmin]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: adaptive
    case_base:
      construction: argmin
  L3-SARSA(λ)[both,reuse,argmax]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: reuse
    case_base:
      construction: argmax
  L3-SARSA(λ)[both,reuse,non_worst]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: reuse
    case_base:
      construction: non_worst
  L3-SARSA(λ)[both,reuse,argmin]:
    heuristic:
      type: cases
      use: both
    schedule:
      preset: reuse
    case_base:
      construction: argmin
  L3-SARSA(λ)[values,argmax]:
    heuristic:
      type: cases
      use: values
      value_reach: nearest
    case_base:
      construction: argmax
  L3-SARSA(λ)[values,argmax,scope]:
    heuristic:
      type: cases
      use: values
      value_reach: scope
    case_base:
      construction: argmax
  L3-SARSA(λ)[values,non_worst]:
    heuristic:
      type: cases
      use: values
      value_reach: nearest
    case_base:
      construction: non_worst
  L3-SARSA(λ)[values,non_worst,scope]:
    heuristic:
      type: cases
      use: values
      value_reach: scope
    case_base:
      construction: non_worst
  L3-SARSA(λ)[values,argmin]:
    heuristic:
      type: cases
      use: values
      value_reach: nearest
    case_base:
      construction: argmin
  L3-SARSA(λ)[values,argmin,scope]:
    heuristic:
      type: cases
      use: values
      value_reach: scope
    case_base:
      construction: argmin
baseline: SARSA(λ)
metrics:
  asymptote_window: 100
  smoothing_window: 25
  thresholds:
  - -4000
  - -3000
  - -2000
  - -1000
  - -400
  confidence: 0.99
  significance_window: 25
