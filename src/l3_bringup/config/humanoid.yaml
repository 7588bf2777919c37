# Experiment 2 of the paper (Sec. 5.2): Acrobot -> PyBullet humanoid stabilisation, full size.
# The paper leaves most of this task open; every choice is a named key with its reason here and
# in README ("Experiment 2"). l3_sim/core/humanoid.py documents the model and the task.
experiment: humanoid
seed: 0
trials: 30

source:                         # Stage 1: Q-learning on the Acrobot (Sec. 5.2: 10 000 episodes)
  domain: acrobot
  domain_options:
    integrator: euler4          # the book's implementations | rk4 (gymnasium Acrobot-v1)
    start: rest                 # (0, 0, 0, 0) as the paper | uniform
    max_steps: 20000            # the paper's episode cap
  episodes: 10000
  # tabular Q-learning (the paper: "Q-learning", no discretisation given): one tiling cutting
  # each variable into 6 intervals as Sutton (1996) did (+-pi, +-pi, +-4pi, +-9pi); with 10
  # intervals the same learner did not settle within 2000 episodes (README)
  learner: {algorithm: q_learning, alpha: 0.2, gamma: 1.0, epsilon: 0.0}
  tile_coding: {num_tilings: 1, memory_size: 65536, num_actions: 3,
                tile_widths: [1.0471975511965976, 1.0471975511965976, 4.1887902047863905, 9.42477796076938]}
  case_trial: -1                # one case base, the last source trial's (as Experiment 1) | per_trial: one per target trial

casebase:
  num_cases: 500
  construction: non_worst       # Sec. 5.2: random state-action samples, the state's worst action discarded
  best_q_variant: paper
  similarity: gaussian          # Eq. 14
  # scope radii tau of every case (Eq. 14) over (theta1, theta2, dtheta1, dtheta2): 20 deg on the
  # two angles the humanoid is read by (theta1 <-> ankle, theta2 <-> knee), velocities unbounded;
  # with similarity >= 0.5 a case answers within about 17 deg, so 500 cases spread over the
  # Acrobot's (2 pi)^2 angles leave about 3 candidates near any humanoid posture
  scope: [0.349, 0.349, .inf, .inf]
  threshold: 0.5                # Gaussian similarity >= 0.5 (the paper gives no value)

mapping:                        # Stage 2: Hebbian mapping Acrobot -> humanoid (Table 5)
  learning_rate: 0.9
  # the paper gives no bias for Experiment 2: one rule for both experiments, Experiment 1's -0.01
  # (docs/results/DECLARATION-exp2-third-pass.md). The variant -0.5 (chosen earlier because it
  # gave Table 5 on 10 of 10 seeds) runs beside it: --set mapping.bias=-0.5
  bias: -0.01
  iterations: 20000
  activation: code
  parallel: 50                  # robots per physics world while mapping
  source_consequences: [3]      # dtheta2: the actuated joint's rate (Eq. 10's velocity change)
  target_consequences: [2]      # the hip angle: the joint the transfer targets (Fig. 10: [1] knee, [0] ankle)
  after_reset: start            # robots restart often (falls); a pre-reset reference would count the jump

target:                         # Stage 3: the humanoid, Q-learning / HAQL / L3-Q (CB-HAQL)
  domain: humanoid
  domain_options:
    legs: merged
    after_goal: restart         # the 120 s episode goes on: Fig. 8 counts goals per episode
    after_fall: restart
    # Sec. 5.2: U[-20, 20] deg and nothing else; the variant true draws a start inside the goal
    # band again (no goal for no action): --set target.domain_options.start_outside_goal=true
    start_outside_goal: false
  episodes: 400
  # the learner's return goes on across a restart (bootstrap into the new start), the continuing
  # return Fig. 8 counts; the variant attempt ends it at every goal or fall (l3_agent.core.runner)
  restart_return: episode
  learner: {algorithm: q_learning, alpha: 0.25, gamma: 0.9, epsilon: 0.1}   # Sec. 5.2
  # tabular (one tiling) over (ankle, knee, hip, torso pitch, pitch rate): 2.5 deg per joint and
  # pitch cell, 0.25 rad/s per rate cell
  tile_coding: {num_tilings: 1, memory_size: 262144, num_actions: 7,
                tile_widths: [0.0436, 0.0436, 0.0436, 0.0436, 0.25]}
  # the humanoid's state read as the Acrobot's (theta1, theta2, dtheta1, dtheta2) for retrieval,
  # Sec. 5.2's pairing: theta1 <- ankle (foot pitch), theta2 <- knee, the distance on those joint
  # angles; the velocities are out of scope (tau = inf), so the last two indices only fill the
  # shape. The variant learner "L3-Q [torso pitch]" below reads theta1 from the torso pitch.
  projections: [[0, 1, 3, 4]]
  action_projection: [0, 0, -1, -1, -1, -1, 0]   # transfer to the hip: hip+, hip- and none take cases
  schedule:
    xi: 1.0
    xi_decay: 1.0
    eta: 1.0                    # Sec. 5.2: eta = xi = 1
    eta_decay: 1.0
    cutoff_episode: null
    kill_switch_bad_episodes: null
    bad_return: -6000

schedules:                      # as mountain_car.yaml: a learner's `schedule: {preset: NAME}`
  paper: {}                     # target.schedule above (Sec. 5.2: xi = eta = 1, no decay)
  adaptive:                     # per-case credit from deviations (l3_agent.core.schedule); the
    {credit: deviation, deviation: 0.1, credit_rate: 0.01, credit_tolerance: 1.0}
                                # reward +1 at equilibrium, -1 on every other step (as the
                                # mountain cars): kappa 1 is one step's reward

algorithms:
  Q-learning: {heuristic: {type: none}}
  # Eq. 15 as Sec. 5.2 words it: leaning forward -> hip -0.5 deg, backward -> +0.5 deg
  HAQL: {heuristic: {type: hand_coded, rules: humanoid_lean, kind: advantage}}
  L3-Q: {heuristic: {type: cases}}
  # Named variants, where a reading differs from the paper's (docs/experiment-2.md), run beside
  # the paper's learners on at most 10 trials (max_trials; the full figure's time budget):
  # Eq. 15's "HipPitch" read as the hip joint's angle instead of the body's lean
  HAQL [hip joint]: {max_trials: 10, heuristic: {type: hand_coded, rules: humanoid_hip_joint, kind: advantage}}
  # theta1 <- torso pitch instead of the ankle (the body's angle from the vertical)
  L3-Q [torso pitch]: {max_trials: 10, heuristic: {type: cases, projections: [[3, 1, 4, 4]]}}
  # the pairing and the joints that take cases learned by regression scoring (docs/state-mapping.md)
  L3-Q [auto]: {max_trials: 10, heuristic: {type: cases, projections: auto, action_projection: auto}}
  # the L3 family's case-seeded values (docs/transfer.md): the same cases seed Q, no H in the
  # choice; with the paper's pairing and with the torso pitch's
  L3-Q [values]: {max_trials: 10, heuristic: {type: cases, use: values}}
  L3-Q [values, torso pitch]: {max_trials: 10, heuristic: {type: cases, use: values, projections: [[3, 1, 4, 4]]}}

baseline: Q-learning
metrics:
  curve: goals                  # Fig. 8's y axis: times per episode the robot reached equilibrium
  asymptote_window: 50
  smoothing_window: 10
  thresholds: []
  confidence: 0.99
  significance_window: 25
