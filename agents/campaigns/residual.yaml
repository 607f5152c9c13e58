# A training campaign: the residual agent over 3 algorithms × 5 seeds × 2 training seas,
# 30 trials (heave-gym sweep agents/campaigns/residual.yaml; --list prints them).
# Trial algo=sac, seed=0, sea_states=moderate+rough is the committed agent
# agents/models/sac_residual (heave-gym train --warmup 5000 --out agents/models/sac_residual).
name: residual
train:                      # every trial: heave-gym train's options (defaults otherwise)
  warmup: 5000              # critic warm-up, environment steps
algorithms:
  ppo: {warmup: 0}          # the warm-up needs an off-policy algorithm
grid:                       # one trial per combination
  algo: [sac, td3, ppo]
  seed: [0, 1, 2, 3, 4]
  sea_states: [[moderate, rough], [moderate]]
resources:
  cpus: 1                   # per trial: the trainings run on one thread each
evaluate:                   # held-out error of each trial's best_model.zip
  seeds: 20
  sea_states: [moderate, rough]
