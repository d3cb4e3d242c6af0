"""What a plant wrapper passes through: a wrapper changes only ``step`` and ``name``."""

from __future__ import annotations


class PlantWrapper:
    """The plant interface of ``self.plant``: its state size and its initial state."""

    plant: object

    @property
    def n_state(self) -> int:
        return self.plant.n_state

    def initial_state(self, pose, speeds=None):
        return self.plant.initial_state(pose, speeds)
