$schema: "http://json-schema.org/draft-07/schema#"
description: >
  wsrl study configuration. Every key is required unless marked optional; there are no
  hidden defaults in the code. The `methods` entries are completed at load time with
  each method module's own option schema (wsrl/methods/*.py), so a method's options are
  declared next to its code.
type: object
additionalProperties: false
required: [device, torch_threads, precision, tensorboard, seeds, sources, behaviour, phases, evaluation, divergence, resume, statistics, metrics,
           findings, td3, sac, demonstrations, bc, envs, methods, diagnostics, resources]
definitions:
  positive_int: {type: integer, minimum: 1}
  # Steps of one run: at most 1e9 (1,000 times the paper's 1M-step runs; a larger count is a typo).
  step_count: {type: integer, minimum: 1, maximum: 1000000000}
  non_negative_int: {type: integer, minimum: 0}
  probability: {type: number, minimum: 0, maximum: 1}
  positive_number: {type: number, exclusiveMinimum: 0}
  method_name: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
properties:
  device:
    description: torch device of every training job ("cpu", "cuda", "cuda:1", ...)
    type: string
    pattern: "^(cpu|cuda(:[0-9]+)?)$"
  torch_threads:
    description: torch intra-op threads per job; parallelism comes from Snakemake jobs
    $ref: "#/definitions/positive_int"
  precision:
    description: >
      matrix products of the warm-start runs' policy phase: fp32, or bf16 (autocast, fp32 master weights,
      gradients, optimiser state, losses and targets; opt-in, docs/benchmarks.md: the equivalence study says
      whether the study's claims may rest on it). Experts, BC, pretrainings and diagnostics run fp32.
    enum: [fp32, bf16]
  tensorboard:
    description: >
      also write each run's evaluation rows as TensorBoard scalars under <run dir>/tensorboard/ while it trains
      (`tensorboard --logdir data/`); needs the `tensorboard` extra. The curve files stay the record: turning
      it on or off reruns nothing.
    type: boolean
  seeds:
    description: seeds of every warm-start run and of the TD3-from-scratch baseline
    type: array
    items: {$ref: "#/definitions/non_negative_int"}
    minItems: 1
    uniqueItems: true
  sources:
    description: behavioural policy a warm-start run starts from (bc = cloned actor, expert = the expert's own actor)
    type: array
    items: {enum: [bc, expert]}
    minItems: 1
    uniqueItems: true
  behaviour:
    description: >
      behavioural policies from outside the study (docs/own-policy.md), by source name: an env
      lists a name in its `sources` to run warm starts from it. `dataset`: behaviour cloning on a Minari dataset;
      `actor`: a state dict of wsrl's actor (obs -> action) used as π_β directly.
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9_]*$", not: {enum: [bc, expert, none, scripted, external]}}
    additionalProperties:
      oneOf:
        - type: object
          description: behaviour cloning (the bc section's settings) on the demonstrations of a Minari dataset
          additionalProperties: false
          required: [kind, env, dataset]
          properties:
            kind: {const: dataset}
            env: {type: string, description: the env of config.envs whose runs start from it}
            dataset:
              type: string
              description: a dataset id under MINARI_DATASETS_PATH (the study's data/minari when unset), or a path to a dataset directory
            env_differs:
              type: string
              description: optional; why the dataset's recorded env id may differ from `env` (its spaces must still match)
            make:
              description: >
                optional: the study makes the dataset itself (rule make_dataset, under data/minari; `dataset` is then
                wsrl/<env>/<source>-v0), with the imperfect demonstrator of wsrl/demonstrator.py (LunarLander's
                heuristic with a noisy hand, lapses and corrective takeovers)
              type: object
              additionalProperties: false
              required: [demonstrator, episodes, noise, lapse_probability, lapse_steps, takeover_angle, takeover_speed,
                         takeover_steps, seed]
              properties:
                demonstrator: {const: lander_heuristic}
                episodes: {$ref: "#/definitions/positive_int"}
                noise: {type: number, minimum: 0, description: "σ of the pilot's hand, in action units"}
                lapse_probability: {$ref: "#/definitions/probability"}
                lapse_steps: {$ref: "#/definitions/positive_int"}
                takeover_angle: {type: number, exclusiveMinimum: 0, description: "rad of tilt that triggers a takeover"}
                takeover_speed: {type: number, exclusiveMinimum: 0, description: "downward speed that triggers a takeover"}
                takeover_steps: {$ref: "#/definitions/positive_int"}
                seed: {$ref: "#/definitions/non_negative_int"}
        - type: object
          description: a trained actor, used as π_β directly
          additionalProperties: false
          required: [kind, env, file]
          properties:
            kind: {const: actor}
            env: {type: string, description: the env of config.envs whose runs start from it}
            file: {type: string, description: "a torch file holding {actor: <state dict of wsrl.nets.Actor>} or the state dict itself"}
  phases:
    description: warm-start run phases (docs/protocol.md); steps are environment steps from the run's start
    type: object
    additionalProperties: false
    required: [collection_steps, critic_only_steps, total_steps]
    properties:
      collection_steps: {$ref: "#/definitions/step_count"}
      critic_only_steps: {type: integer, minimum: 0, maximum: 1000000000}
      total_steps: {$ref: "#/definitions/step_count"}
  evaluation:
    type: object
    additionalProperties: false
    required: [every_steps, episodes]
    properties:
      every_steps: {$ref: "#/definitions/positive_int"}
      episodes: {$ref: "#/definitions/positive_int"}
  divergence:
    description: what a run does at its first non-finite loss or parameter (docs/troubleshooting.md)
    type: object
    additionalProperties: false
    required: [check_every, on_divergence]
    properties:
      check_every:
        description: env steps between two checks that the logged losses are finite (1 names the exact step)
        $ref: "#/definitions/positive_int"
      on_divergence:
        description: "fail: the job fails naming run, step and quantity; record: the run ends there, its curve has diverged_at"
        enum: [fail, record]
  resume:
    description: a long run's saved state, to continue after a kill (docs/cluster.md)
    type: object
    additionalProperties: false
    required: [every_steps, keep_finished]
    properties:
      every_steps:
        description: env steps between two saves of a run's state (also saved at once on SIGTERM)
        $ref: "#/definitions/positive_int"
      keep_finished:
        description: a finished TD3-loop run (warm start, from-scratch baseline) keeps its final state, so that raising phases.total_steps continues it instead of training it again (disk - the run's replay buffer)
        type: boolean
  resources:
    description: what each job asks a scheduler for (docs/cluster.md); the cost model is wsrl/resources.py
    type: object
    additionalProperties: false
    required: [safety_factor, min_runtime_minutes]
    properties:
      safety_factor:
        description: the estimated runtime and memory are multiplied by it (cluster nodes differ from the measuring machine)
        type: number
        minimum: 1
      min_runtime_minutes: {$ref: "#/definitions/positive_int", description: "no job asks for less"}
  statistics:
    description: intervals over seeds (wsrl/statistics.py) and the verdicts of results/findings.md
    type: object
    additionalProperties: false
    required: [confidence, resamples, method, seed, min_seeds]
    properties:
      confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "level of every interval"}
      resamples: {type: integer, minimum: 100, description: "bootstrap resamples per interval (the bootstrap methods)"}
      method:
        enum: [student_t, percentile, basic, BCa]
        description: "student_t: t interval with the jackknife se over seeds; else scipy.stats.bootstrap's method"
      seed: {$ref: "#/definitions/non_negative_int", description: "seed of every resampling"}
      min_seeds:
        description: a finding with fewer seeds is inconclusive whatever its interval
        type: integer
        minimum: 2
  metrics:
    description: definitions behind the tables (docs/metrics.md)
    type: object
    additionalProperties: false
    required: [final_evaluations]
    properties:
      final_evaluations:
        description: final performance is the mean of a run's last this many evaluations (of its policy phase)
        $ref: "#/definitions/positive_int"
  findings:
    description: thresholds of the rules of results/findings.md (docs/statistics.md)
    type: object
    additionalProperties: false
    required: [severe_drop, most_of_the_drop, not_reduced_margin]
    properties:
      severe_drop:
        description: "claim a: a drop is severe when the mean curve falls by more than this fraction of |R_0|"
        type: number
        exclusiveMinimum: 0
      most_of_the_drop:
        description: "claim b: the expert's critic removes most of the drop when it removes more than this fraction"
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
      not_reduced_margin:
        description: "claim e: the Q-net penalty does not reduce the drop significantly when it removes less than this fraction"
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
  td3:
    description: TD3 hyperparameters, shared by experts, the from-scratch baseline and every off-policy method
    type: object
    additionalProperties: false
    required: [hidden_sizes, batch_size, actor_lr, critic_lr, discount, tau, policy_noise, noise_clip,
               policy_delay, exploration_noise, buffer_size, random_steps]
    properties:
      hidden_sizes:
        type: array
        items: {$ref: "#/definitions/positive_int"}
        minItems: 1
      batch_size: {$ref: "#/definitions/positive_int"}
      actor_lr: {$ref: "#/definitions/positive_number"}
      critic_lr: {$ref: "#/definitions/positive_number"}
      discount: {$ref: "#/definitions/probability"}
      tau: {$ref: "#/definitions/probability"}
      policy_noise: {type: number, minimum: 0}
      noise_clip: {type: number, minimum: 0}
      policy_delay: {$ref: "#/definitions/positive_int"}
      exploration_noise: {type: number, minimum: 0}
      buffer_size:
        description: replay buffer rows; at most 1e8 (Humanoid's 1M rows take 2.9 GB, so 1e8 takes 290 GB)
        type: integer
        minimum: 1
        maximum: 100000000
      random_steps:
        description: uniform-random steps before updates start, for TD3 from scratch (experts and baseline)
        $ref: "#/definitions/non_negative_int"
  sac:
    description: >
      SAC hyperparameters (base of sac, ws_sac and ccl_pqd_sac; CleanRL's sac_continuous_action.py settings); its
      networks' hidden sizes and the buffer size are config.td3's (π_β's network is the Gaussian's mean)
    type: object
    additionalProperties: false
    required: [batch_size, actor_lr, critic_lr, temperature_lr, discount, tau, policy_frequency, log_std_min,
               log_std_max, initial_log_std, initial_temperature, scratch_initial_temperature, scratch_random_steps]
    properties:
      batch_size: {$ref: "#/definitions/positive_int"}
      actor_lr: {$ref: "#/definitions/positive_number"}
      critic_lr: {$ref: "#/definitions/positive_number"}
      temperature_lr: {$ref: "#/definitions/positive_number"}
      discount: {$ref: "#/definitions/probability"}
      tau: {$ref: "#/definitions/probability"}
      policy_frequency:
        description: critic updates between two rounds of actor and temperature updates, and the updates per round
        $ref: "#/definitions/positive_int"
      log_std_min: {type: number}
      log_std_max: {type: number}
      initial_log_std:
        description: log σ of the warm-started Gaussian at step 0, in every state (docs/methods.md measures it)
        type: number
      initial_temperature:
        description: the temperature α at step 0 of a warm start (docs/methods.md measures it)
        $ref: "#/definitions/positive_number"
      scratch_initial_temperature:
        description: the temperature α at step 0 of SAC from scratch (method sac; CleanRL's 1)
        $ref: "#/definitions/positive_number"
      scratch_random_steps:
        description: uniform-random steps before SAC from scratch learns (method sac; CleanRL's learning_starts 5K)
        $ref: "#/definitions/non_negative_int"
  demonstrations:
    type: object
    additionalProperties: false
    required: [episodes, exploration_noise]
    properties:
      episodes: {$ref: "#/definitions/positive_int"}
      exploration_noise: {type: number, minimum: 0}
  bc:
    type: object
    additionalProperties: false
    required: [lr, batch_size, steps, seed]
    properties:
      lr: {$ref: "#/definitions/positive_number"}
      batch_size: {$ref: "#/definitions/positive_int"}
      steps: {$ref: "#/definitions/positive_int", description: default BC steps; an env may override}
      seed: {$ref: "#/definitions/non_negative_int"}
  envs:
    description: environments of the study, by gymnasium id
    type: object
    minProperties: 1
    propertyNames: {enum: [HalfCheetah-v5, Hopper-v5, Ant-v5, Humanoid-v5, FetchPush-v4, FetchSlide-v4, FetchPickAndPlace-v4,
                           LunarLanderContinuous-v3]}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [expert]
      properties:
        expert:
          oneOf:
            - type: object
              description: TD3 expert trained from scratch, snapshotted at each target level
              additionalProperties: false
              required: [kind, levels, max_steps]
              properties:
                kind: {const: td3}
                seed: {$ref: "#/definitions/non_negative_int", description: seed of the TD3 run whose snapshots are the experts (one candidate; or seeds)}
                seeds:
                  description: candidate seeds, tried in order (given, they replace seed); each level's expert is the first seed's run that reaches it
                  type: array
                  items: {$ref: "#/definitions/non_negative_int"}
                  minItems: 1
                  uniqueItems: true
                plateau_evaluations:
                  description: stop a candidate seed after this many evaluations without a new best return (a plateau); absent, only max_steps stops it
                  $ref: "#/definitions/step_count"
                plateau_min_gain:
                  description: with plateau_evaluations, a new best counts as progress only if it beats the best that last counted by more than this fraction of the level (noise on a plateau makes tiny new bests); absent, 0
                  type: number
                  minimum: 0
                levels:
                  description: target evaluation returns; an expert is the first evaluation at or above each
                  type: array
                  items: {type: number}
                  minItems: 1
                  uniqueItems: true
                max_steps: {$ref: "#/definitions/step_count", description: budget to reach every level; the run fails past it}
            - type: object
              description: hand-written scripted expert (Fetch tasks)
              additionalProperties: false
              required: [kind]
              properties:
                kind: {const: scripted}
            - type: object
              description: no expert; the env's runs start from its config.behaviour sources (e.g. a dataset)
              additionalProperties: false
              required: [kind]
              properties:
                kind: {const: none}
        max_episode_steps:
          description: optional time limit override (Fetch uses 100; smoke configs shorten MuJoCo episodes)
          $ref: "#/definitions/positive_int"
        bc_steps: {$ref: "#/definitions/positive_int", description: optional override of bc.steps}
        demo_episodes: {$ref: "#/definitions/positive_int", description: optional override of demonstrations.episodes}
        methods:
          description: optional subset of `methods` run on this env (default every configured method)
          type: array
          items: {$ref: "#/definitions/method_name"}
          uniqueItems: true
        level_methods:
          description: >
            optional, an env with a TD3 expert: expert level -> the subset of the env's methods run from
            that level's expert (a level not named runs every method of the env), e.g. a second level that
            runs only Fig 1's variants and CCL-PQD
          type: object
          minProperties: 1
          additionalProperties:
            type: array
            items: {$ref: "#/definitions/method_name"}
            minItems: 1
            uniqueItems: true
        sources:
          description: optional; this env's sources, from `sources` and the names of `behaviour` for this env
          type: array
          items: {type: string}
          minItems: 1
          uniqueItems: true
  diagnostics:
    description: >
      the paper's analyses of extrapolation error (Figs 4-7, 9) on Q_NL (the fresh critic after the
      critic-only phase, from the shared pretraining) and Q_β (the expert's critic)
    type: object
    additionalProperties: false
    required: [envs, seeds, noise_samples, percentile_states, histogram_states, histogram_bins, checkpoint_steps]
    properties:
      envs:
        description: envs to analyse (they need a TD3 expert, for Q_β, and ws_td3 among their methods)
        type: array
        items: {type: string}
        uniqueItems: true
      seeds:
        description: warm-start seeds to analyse (a subset of `seeds`)
        type: array
        items: {$ref: "#/definitions/non_negative_int"}
        uniqueItems: true
      noise_samples: {$ref: "#/definitions/positive_int", description: "ε ~ U(0, 1)^d samples per state (Figs 5, 6)"}
      percentile_states: {$ref: "#/definitions/positive_int", description: "states behind the mean percentile (Fig 6)"}
      histogram_states: {$ref: "#/definitions/positive_int", description: "states shown as histograms (Fig 6)"}
      histogram_bins: {$ref: "#/definitions/positive_int"}
      checkpoint_steps:
        description: steps after the critic-only phase at which every warm-start run saves actor and critic
        type: array
        items: {$ref: "#/definitions/positive_int"}
        uniqueItems: true
  methods:
    description: methods of the study and their alpha grids; options per method come from its module
    type: object
    minProperties: 1
