# CTO v2 (issue 28, reports/cto-v2/README.md): robust references on the v1 Laikago tasks, three passes of
# `bench cto` per task (9 stages, phase gait, 8 perturbed starts per candidate, no vanilla baseline),
# each pass warm-started from the previous pass's buffer (pass 1 from the committed v0 buffers
# results/cto/<task>/curricular, read from the repository), then the perturbation tables (`bench cto
# --robustness`, 50 perturbed starts per stage) of every pass, of the chosen buffers (jump-up pass 3,
# hurdle pass 2: reports/cto-v2/) and of the v0 buffers. The settings are those each pass's manifest
# records (results/cto-v2/<task>/pass<N>/curricular/manifest.json: pass 2 and 3 --target 0.85 --seed
# 1 / 2; hurdle pass 3 40 generations, --sigma-warm 0.15, 2 workers); the committed passes ran from
# the commits in those manifests, and pass 1's buffers were rebuilt at 667cde0 (README). `bench campaign
# show cto-v2 --root .` prints the commands of the committed run; without --root every path lies under
# runs/campaign/cto-v2/.
name: cto-v2
description: CTO v2 robust references, jump-up and hurdle (v1 envs), three passes each, perturbation tables
x-common: &common  # the settings every pass shares (an x- key holds YAML anchors only)
  env_version: v1
  stages: 9
  gait: phase
  perturbations: 8
  popsize: 16
  iterations: 25
  extra_iterations: 2
  sigma_warm: 0.1
  no_vanilla: true
  val_trials: 32
  select_trials: 24
  workers: 1
steps:
  - name: pass1-jump_up
    kind: cto
    task: jump_up
    horizon_steps: 90
    <<: *common
    target: 0.9
    init: results/cto/jump_up/curricular
    from_repository: [results/cto/jump_up/curricular]
    out: results/cto-v2/jump_up/pass1
  - name: pass1-hurdle
    kind: cto
    task: hurdle
    horizon_steps: 100
    <<: *common
    target: 0.9
    init: results/cto/hurdle/curricular
    from_repository: [results/cto/hurdle/curricular]
    out: results/cto-v2/hurdle/pass1
  - name: robustness-pass1
    kind: cto
    variants: [jump_up, hurdle]
    task: '{variant}'
    robustness: results/cto-v2/{variant}/pass1/curricular
    trials: 50
    workers: 2
    report_dir: reports/cto-v2/pass1
  - name: pass2-jump_up
    kind: cto
    task: jump_up
    horizon_steps: 90
    <<: *common
    target: 0.85
    seed: 1
    init: results/cto-v2/jump_up/pass1/curricular
    out: results/cto-v2/jump_up/pass2
  - name: pass2-hurdle
    kind: cto
    task: hurdle
    horizon_steps: 100
    <<: *common
    target: 0.85
    seed: 1
    init: results/cto-v2/hurdle/pass1/curricular
    out: results/cto-v2/hurdle/pass2
  - name: robustness-pass2
    kind: cto
    task: jump_up
    robustness: results/cto-v2/jump_up/pass2/curricular
    trials: 50
    workers: 2
    report_dir: reports/cto-v2/pass2
  - name: pass3-jump_up
    kind: cto
    task: jump_up
    horizon_steps: 90
    <<: *common
    target: 0.85
    seed: 2
    init: results/cto-v2/jump_up/pass2/curricular
    out: results/cto-v2/jump_up/pass3
  - name: pass3-hurdle
    kind: cto
    task: hurdle
    horizon_steps: 100
    <<: *common
    iterations: 40
    sigma_warm: 0.15
    workers: 2
    target: 0.85
    seed: 2
    init: results/cto-v2/hurdle/pass2/curricular
    out: results/cto-v2/hurdle/pass3
  - name: robustness-pass3
    kind: cto
    task: hurdle
    robustness: results/cto-v2/hurdle/pass3/curricular
    trials: 50
    workers: 2
    report_dir: reports/cto-v2/pass3
  - name: robustness-jump_up
    kind: cto
    task: jump_up
    robustness: results/cto-v2/jump_up/pass3/curricular
    trials: 50
    workers: 2
    report_dir: reports/cto-v2
  - name: robustness-hurdle
    kind: cto
    task: hurdle
    robustness: results/cto-v2/hurdle/pass2/curricular
    trials: 50
    workers: 2
    report_dir: reports/cto-v2
  - name: robustness-v0
    kind: cto
    variants: [jump_up, hurdle]
    task: '{variant}'
    robustness: results/cto/{variant}/curricular
    from_repository:
      - results/cto/{variant}/curricular
    trials: 50
    workers: 1
    report_dir: reports/cto-v2/v0-buffers
