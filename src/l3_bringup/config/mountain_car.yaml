# Experiment 1 of the paper (Sec. 5.1): 2D mountain car -> 3D mountain car, full size.
# Every place where the paper and the authors' code (Bianchi 2014) disagree is a named key;
# the value here reproduces the paper's Tables 2-3 as the authors ran them, the comment gives
# the other reading. README "Paper vs. code settings" lists them all.
experiment: mountain_car
seed: 0
trials: 30

source:                         # Stage 1: learn 2D mountain car with SARSA(lambda)
  domain: mountain_car_2d
  domain_options:
    thrust: 0.001               # paper text 0.0007; all code 0.001
    position_max: 0.6           # paper Eq. 9 clips at 0.5
    start: fixed                # fixed (-0.5, 0) as Sutton's code | uniform | gym
    max_steps: 10000
    inelastic_walls: none       # as Sutton's C code runs: its float32 state never equals the
                                # double bound -1.2, so the left wall never zeroes the velocity
                                # (the book's text: left)
  episodes: 200
  learner: {algorithm: sarsa_lambda, alpha: 0.5, lambda: 0.9, gamma: 1.0, epsilon: 0.0}
  tile_coding: {num_tilings: 10, memory_size: 10000, tile_widths: [0.2125, 0.0175], num_actions: 3}
  case_trial: -1                # cases from the last trial's weights (the authors' loop) | per_trial: one base per target trial

casebase:                       # Stage 1 output: how cases are built and retrieved
  num_cases: 500
  construction: argmax          # argmax | non_worst | best_q | argmin
  best_q_variant: paper         # paper: N best of N*1000 | code: best of 500 per case
  similarity: manhattan         # Eq. 11
  threshold: 0.10               # paper: "a pre-defined threshold"; code: 0.10

mapping:                        # Stage 2: Hebbian action mapping (Algorithm 4)
  learning_rate: 0.9
  bias: -0.01                   # paper 0.01 (then Table 1 is not reproduced)
  iterations: 500000            # paper 100000
  activation: code              # code: y=+1 iff sum > 0 | paper (Eq. 7): sum >= 0
  parallel: 1000
  source_consequences: [1]      # state indices whose change measures an action (x_dot)
  target_consequences: [1, 3]   # x_dot, y_dot
  after_reset: pre_reset        # map2Dto3D.cpp: after a reset, Eq. 10's change is from the velocity
                                # before it | start: from the restarted car's start velocity

target:                         # Stage 3: learn 3D mountain car
  domain: mountain_car_3d
  domain_options:
    thrust: 0.001
    start: fixed                # (-0.5, -0.5, 0, 0) as mcar3D.cpp
    max_steps: 5000             # learn3D.cpp MAX_STEPS
    inelastic_walls: none       # as mcar3D.cpp runs (float32 state == double bound never holds);
                                # its intent and Partalas's RL-Glue code: both
  episodes: 1000                # paper 1000 (the code runs 1100)
  learner: {algorithm: sarsa_lambda, alpha: 0.2, lambda: 0.95, gamma: 1.0, epsilon: 0.0,
            initial_weight_noise: 0.0}   # paper: "randomly initiated"; code: 0
  tile_coding: {num_tilings: 16, memory_size: 102400, num_actions: 5,
                tile_widths: [0.2125, 0.0175, 0.2125, 0.0175],
                input_order: [0, 2, 1, 3]}   # the code tiles (x, y, x_dot, y_dot)
  projections: [[0, 1], [2, 3]]          # Eq. 11: (x, x_dot) and (y, y_dot)
  action_projection: [-1, 0, 0, 1, 1]    # neutral none; west/east on x; south/north on y
  schedule:
    xi: 1.0
    xi_decay: 0.999999          # code; the paper's "decay of 1e-4" as 0.9999
    eta: 1.0
    eta_decay: 1.0
    cutoff_episode: null        # Fig. 7c
    kill_switch_bad_episodes: 100   # code's BAD_H_TRESHOLD; null = the paper (none)
    bad_return: -4990

schedules:                      # named heuristic schedules: a learner's `schedule: {preset: NAME}`
  paper: {}                     # target.schedule as above (the authors' code: xi decay, kill switch)
  xi_decay:                     # Fig. 7b: the paper's "decay of 1e-4" per episode, no kill switch
    {xi_decay: 0.9999, kill_switch_bad_episodes: null}
  eta_decay:                    # Fig. 7a (its decay is not given; 0.99 per episode)
    {xi_decay: 1.0, eta_decay: 0.99, kill_switch_bad_episodes: null}
  cutoff:                       # Fig. 7c: no heuristic from episode 100 on
    {xi_decay: 1.0, cutoff_episode: 100, kill_switch_bad_episodes: null}
  adaptive:                     # per-case credit from deviations (l3_agent.core.schedule), no kill switch
    {xi_decay: 1.0, kill_switch_bad_episodes: null, credit: deviation, deviation: 0.1,
     credit_rate: 0.01, credit_tolerance: 1.0}
  # probabilistic policy reuse (pi-reuse, Fernandez & Veloso 2006; l3_agent.core.schedule): a
  # retrieved case is followed with probability psi = 0.995^episode, else the learner acts on its
  # own Q; psi halves about every 140 episodes and is below 1 % from episode 920, so the last
  # 100-episode window (the asymptote) is the learner's own policy. No kill switch
  reuse:
    {xi_decay: 1.0, kill_switch_bad_episodes: null, reuse: 1.0, reuse_decay: 0.995}

value_transfer:                 # Tables 2-3's value-transfer baselines (l3_bringup.value_baselines)
  transitions: 2000             # random one-step transitions per task for the regression (MASTER's
                                # exploration; its cost is not in the learning curves, as in the paper)
  degree: 5                     # polynomial degree of the one-step model (the papers' regressors differ)
  timrla_projections: [[0, 1], [2, 3]]   # TiMRLA's given mappings: (x, x_dot), (y, y_dot)
  master_weight: 1.0            # MASTER: the prior is the sum over its learned projections
  seed: 11

algorithms:                     # target learners; keys are the labels printed
  SARSA(λ): {heuristic: {type: none}}
  HA-SARSA(λ):
    heuristic: {type: hand_coded, rules: mountain_car_3d_velocity, kind: constant}
    schedule:
      eta: 1.0                  # code: eta = 1; paper Eq. 13: +100
      kill_switch_bad_episodes: null   # learn3D.cpp gates only its L3 block with BAD_H_TRESHOLD
  L3-SARSA(λ): {heuristic: {type: cases}}

baseline: SARSA(λ)              # the no-transfer learner of jumpstart and transfer ratio
metrics:
  asymptote_window: 100
  smoothing_window: 25
  thresholds: [-4000, -3000, -2000, -1000, -400]
  confidence: 0.99              # per-episode Student t-test (Figs. 4, 9)
  significance_window: 25       # significant until the episode before the first 25 quiet episodes
