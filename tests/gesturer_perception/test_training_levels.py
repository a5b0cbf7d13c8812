"""Training keeps going when another object's box lies outside every level of the class's roots."""

import numpy as np

from lab.gesturer_training.training import LabelledImage, TrainingConfig, train_class
from tests.gesturer_perception.tile_images import make_images


def test_an_other_object_far_larger_than_the_class_is_skipped_not_a_crash():
    rng = np.random.default_rng(0)
    train, validation = make_images(40, rng), make_images(20, rng)
    # A box the size of the whole image: its root level lies above every level the class's
    # 14-36 px tiles use, so no level is near it (mug seeds 5 and 6 stopped here).
    huge = (0.0, 0.0, 160.0, 120.0)
    train = [LabelledImage(rgb=image.rgb, boxes={**image.boxes, "wall": huge}) for image in train]
    model = train_class(
        "tile", train, validation, 0.0, np.random.default_rng(1), TrainingConfig(n_views=1, latent_rounds=2)
    )
    assert model.symbol == "tile"
