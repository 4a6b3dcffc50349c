"""Training: PPO in pure JAX, the delay curriculum, the baselines, checkpoints (``docs/training.md``).

Modules: ``config`` (the dataclasses, each checking its fields), ``curriculum`` (stages and their
schedule), ``presets``, ``methods`` (full and the baselines, the paper's labels), ``distribution``
(log-probabilities of the learned part of an action), ``networks``, ``ppo`` (GAE, the loss, one
jitted training iteration), ``environment`` (the config's environment), ``loop`` (the trainer and
the run loop), ``run_folder`` (config, checkpoints, records, resumption), ``checkpoint`` (the file
format), ``policy`` (``load_policy``, ``make_act``), ``records``, ``progress``, ``commands``
(``rtmr train``).
"""
