import numpy as np
import pytest

from lab.gesturer_training.training import TrainingConfig, train_class

from .tile_images import make_images


@pytest.fixture(scope="session")
def tile_model():
    """A one-view model of the synthetic red tile, trained in a few seconds."""
    rng = np.random.default_rng(0)
    train, validation = make_images(60, rng), make_images(30, rng)
    return train_class(
        "tile", train, validation, 0.0, np.random.default_rng(1), TrainingConfig(n_views=1, latent_rounds=3)
    )
