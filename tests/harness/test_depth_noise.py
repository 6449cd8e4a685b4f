"""The structured-light depth model: seeded, noise growing with distance squared, no reading
at depth edges; and the harness's observations built from it."""

import dataclasses

import numpy as np

from sim_harness.depth_noise import DepthNoise


def step_scene():
    """Left half a wall at 1 m, right half at 3 m, a background strip (no reading) on top."""
    depth = np.ones((200, 200), np.float32)
    depth[:, 100:] = 3.0
    depth[:20] = 0.0
    return depth


def test_noise_is_seeded_and_grows_with_distance_squared():
    noise, depth = DepthNoise(), step_scene()
    first = noise.apply(depth, np.random.default_rng(1))
    assert np.array_equal(first, noise.apply(depth, np.random.default_rng(1)))
    assert not np.array_equal(first, noise.apply(depth, np.random.default_rng(2)))
    near = (first - depth)[40:, 10:90][first[40:, 10:90] > 0]
    far = (first - depth)[40:, 110:190][first[40:, 110:190] > 0]
    assert abs(near.std() / noise.sigma(1.0) - 1) < 0.05 and abs(far.std() / noise.sigma(3.0) - 1) < 0.05
    assert far.std() / near.std() > 7  # 0.0140 m against 0.0019 m (Nguyen et al.'s fit)
    assert abs(near.mean()) < 3 * noise.sigma(1.0) / np.sqrt(near.size)  # unbiased


def test_depth_edges_read_nothing_and_the_rest_keeps_its_reading():
    noise, depth = DepthNoise(), step_scene()
    noisy = noise.apply(depth, np.random.default_rng(0))
    missing = (noisy == 0) & (depth > 0)
    assert missing[40:, 98:102].all()  # both sides of the 2 m step, edge_width 2 px
    assert missing[20:22, :].all()  # the wall's border with the background
    assert not missing[40:, :95].any() and not missing[40:, 105:].any()
    assert (noisy[:20] == 0).all()  # no reading stays no reading
    kept = DepthNoise(edge_dropout=0.0).apply(depth, np.random.default_rng(0))
    assert (kept[20:] > 0).all()  # without dropout every reading stays


def test_the_harness_observes_through_the_noise_model(env):
    options = {"object": "pen-2", "task": "uncapping"}
    clean, _ = env.reset(seed=3, options=options)
    env.config = dataclasses.replace(env.config, depth_noise=DepthNoise())
    try:
        noisy, _ = env.reset(seed=3, options=options)
        again, _ = env.reset(seed=3, options=options)
    finally:
        env.config = dataclasses.replace(env.config, depth_noise=None)
    assert np.array_equal(noisy.depth, again.depth) and np.array_equal(noisy.points, again.points)
    assert np.array_equal(noisy.mask, clean.mask)  # the segmenter sees the same object
    lost = clean.mask & (clean.depth > 0) & (noisy.depth == 0)
    assert 0.01 < lost.sum() / clean.mask.sum() < 0.5  # its silhouette has no depth
    both = clean.mask & (noisy.depth > 0)
    error = np.abs(noisy.depth - clean.depth)[both]
    assert np.median(error) > 0.5 * DepthNoise().axial_base  # noisy, ...
    assert np.median(error) < 3 * DepthNoise().sigma(clean.depth[both].max())  # ... within the model's spread
    u, v = noisy.point_pixels.T
    assert (noisy.depth[v, u] > 0).all()  # points come only from pixels with a reading
    # Plane-fit normals survive the noise (central differences gave a median cosine of 0.80).
    clean_at = {tuple(p): n for p, n in zip(clean.point_pixels.tolist(), clean.point_normals, strict=True)}
    shared = [
        (n, clean_at[tuple(p)])
        for p, n in zip(noisy.point_pixels.tolist(), noisy.point_normals, strict=True)
        if tuple(p) in clean_at
    ]
    assert len(shared) > 1000 and np.median([a @ b for a, b in shared]) > 0.95
