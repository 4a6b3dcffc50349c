"""Training: PPO in pure JAX, the delay curriculum, the baselines, checkpoints (``docs/training.md``).

Modules: ``config`` (the dataclasses), ``presets``, ``methods`` (full and the baselines),
``distribution`` (log-probabilities of the learned part of an action), ``networks``, ``ppo`` (GAE,
the loss, one jitted training iteration), ``evaluation``, ``loop`` (stages, records, checkpoints,
resumption), ``checkpoint`` (files, ``load_policy``), ``records``, ``progress``, ``commands``
(``rtmr train``).
"""
