import numpy as np

from fvs_rsi.vision.edge_band import vote_wall


def straight_edge(rng: np.random.Generator, share: float) -> tuple[np.ndarray, np.ndarray]:
    """Wall on columns >= 20 of a 40x40 image, a share of the 2-px band on both sides of the
    edge flipped (mixed pixels); nothing invalid."""
    wall = np.zeros((40, 40), bool)
    wall[:, 20:] = True
    band = np.zeros_like(wall)
    band[:, 18:22] = True
    flip = band & (rng.random(wall.shape) < share)
    return wall ^ flip, np.ones_like(wall)


def test_minority_mixed_pixels_are_voted_back():
    rng = np.random.default_rng(0)
    noisy, valid = straight_edge(rng, 0.3)
    voted = vote_wall(noisy, valid)
    truth = np.zeros_like(noisy)
    truth[:, 20:] = True
    assert np.count_nonzero(voted[1:-1] != truth[1:-1]) < 0.75 * np.count_nonzero(
        noisy[1:-1] != truth[1:-1]
    )
    # The edge stays where it was: per row, the first wall column is 20 on average (38 rows,
    # each within about ±1 column: 0.5 is three standard errors).
    first = np.argmax(voted[1:-1], axis=1)
    assert abs(np.mean(first) - 20.0) < 0.5


def test_no_depth_does_not_grow_the_wall_and_speckle_in_the_wall_is_filled():
    wall = np.ones((20, 20), bool)
    valid = np.ones_like(wall)
    valid[5, 14] = valid[12, 12] = False  # speckle inside the wall
    valid[:, :8] = False  # the inside of a hole with nothing behind, on the left
    wall &= valid
    voted = vote_wall(wall, valid)
    assert voted[5, 14] and voted[12, 12]
    # Beside no depth the wall does not grow into it (at most 3-5 wall neighbours there).
    assert not voted[:, :8].any()
    assert voted[:, 8:].all()
    # A column of mixed pixels (depth, not wall) along the no-depth edge: the wall beside them
    # does not outvote them, since the no-depth side counts half against the wall.
    mixed = wall.copy()
    mixed[:, 8] = False
    assert not vote_wall(mixed, valid)[2:-2, 8].any()
    # A lone mixed pixel inside the wall is voted back.
    lone = wall.copy()
    lone[15, 12] = False
    assert vote_wall(lone, valid)[15, 12]
