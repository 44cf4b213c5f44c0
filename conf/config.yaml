# python -m marine_rl.train +scenario=<navigation|collision|mpe_speaker_listener> +algo=<maddpg|iddpg|mappo|ippo|pid>
#                           [+channel=<perfect|blocked|bsc|awgn>] [+experiment=<preset>] [key=value ...]
# Schemas: marine_rl/config.py (run), marine_rl/algos/*.py (algo), marine_rl/envs/*.py (scenario),
# marine_rl/comm/channels.py (channel).
seed: 0
device: cpu
experiment:
  frames: null            # total env steps; null = scenario default (marine_rl.config.EXPERIMENT_DEFAULTS)
  num_envs: null          # envs collected in parallel; null = scenario default
  eval_interval: 50000    # frames between evaluations
  eval_episodes: 200      # episodes per training-time evaluation
  final_eval_episodes: 1000
  eval_seed: 10000        # evaluation seeds are eval_seed + seed (held out from training seeds)
  checkpoint_interval: 50000
  threads: 1              # torch threads; 1 is fastest for these small networks on CPU
  progress: true
  keep_best: false        # also save best.pt (best training-time evaluation) and score it: eval_best.json
  output_dir: null        # null = Hydra's run dir
hydra:
  job:
    chdir: false
