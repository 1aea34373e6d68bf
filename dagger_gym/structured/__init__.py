"""Structured prediction with inference machines trained by DAgger (reference §4.2).

A graph's nodes are labelled by a learned probabilistic classifier applied over the whole graph
several times, its outputs passed along the edges as messages (like loopy belief propagation's),
and DAgger (Algorithm 4.2) trains that classifier on the inputs its own inference meets.

- :mod:`~dagger_gym.structured.graph`: :class:`Graph` (nodes, directed edges both ways, types).
- :mod:`~dagger_gym.structured.inference`: :class:`InferenceMachine` (BP-style or mean-field
  messages, batched passes in torch).
- :mod:`~dagger_gym.structured.classifiers`: the logistic linear classifier and an MLP.
- :mod:`~dagger_gym.structured.training`: :class:`GraphSplits` (what DAgger trains on: the
  trainer is :class:`dagger_gym.trainers.StructuredDAgger`, on the library's round loop),
  back-propagation through the passes (from scratch, or from DAgger's solution).
- :mod:`~dagger_gym.structured.crf`: the baseline, a pairwise CRF (pseudo-likelihood, or
  approximate maximum likelihood with loopy BP's beliefs), and its inference,
  :mod:`~dagger_gym.structured.loopy_bp`.
- :mod:`~dagger_gym.structured.metrics`: accuracy, macro-F1, micro-F1 (Table 1's scores).
"""

from __future__ import annotations

from dagger_gym.structured.classifiers import (
    CLASSIFIERS,
    MLPClassifier,
    default_learner,
    make_classifier,
)
from dagger_gym.structured.crf import CRF_METHODS, PairwiseCRF
from dagger_gym.structured.graph import Graph
from dagger_gym.structured.inference import (
    MESSAGES,
    GraphTensors,
    InferenceMachine,
    Inputs,
    input_size,
)
from dagger_gym.structured.metrics import confusion, scores
from dagger_gym.structured.training import GraphSplits, TrainingResult, evaluate, train_backprop

__all__ = [
    "CLASSIFIERS",
    "CRF_METHODS",
    "MESSAGES",
    "Graph",
    "GraphSplits",
    "GraphTensors",
    "InferenceMachine",
    "Inputs",
    "MLPClassifier",
    "PairwiseCRF",
    "TrainingResult",
    "confusion",
    "default_learner",
    "evaluate",
    "input_size",
    "make_classifier",
    "scores",
    "train_backprop",
]
