"""The aggregated dataset of the reductions (reference Algorithm 4.1), its file and exports.

Minari support (``AggregatedDataset.to_minari`` / ``from_minari``) is optional: importing this
package never imports ``minari``.
"""

from dagger_gym.data.dataset import AggregatedDataset
from dagger_gym.data.errors import DatasetError
from dagger_gym.data.validation import check_compatible

__all__ = ["AggregatedDataset", "DatasetError", "check_compatible"]
