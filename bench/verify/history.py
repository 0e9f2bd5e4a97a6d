"""In-memory samples of a run at the record rate: what the checks and plots are computed on."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class History:
    """Column store: `append` a dict per sample, then read columns as numpy arrays."""

    columns: dict[str, list] = field(default_factory=dict)

    def append(self, sample: dict) -> None:
        for name, value in sample.items():
            self.columns.setdefault(name, []).append(value)

    def __getitem__(self, name: str) -> np.ndarray:
        return np.asarray(self.columns[name])

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        return len(self.columns.get("t_s", ()))
