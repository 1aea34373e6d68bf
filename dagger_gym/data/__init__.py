"""The aggregated dataset of the reductions (reference Algorithm 4.1)."""

from dagger_gym.data.dataset import AggregatedDataset, DatasetError

__all__ = ["AggregatedDataset", "DatasetError"]
