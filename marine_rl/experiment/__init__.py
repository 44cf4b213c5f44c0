"""Orchestration: the ``Experiment``, evaluation and metrics, checkpoints, trained policies."""

from marine_rl.experiment.evaluation import evaluate_policy
from marine_rl.experiment.experiment import Experiment, RunInterrupted, train
from marine_rl.experiment.policy import evaluate_checkpoint, load_policy

__all__ = [
    "Experiment",
    "RunInterrupted",
    "evaluate_checkpoint",
    "evaluate_policy",
    "load_policy",
    "train",
]
