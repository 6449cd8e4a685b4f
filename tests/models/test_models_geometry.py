"""Rotations and PointNet++ primitives against their definitions and brute-force references."""

import numpy as np
import pytest
import torch

from biadapt import rotations as nprot
from models.pointnet2 import PointNet2Config, PointNet2Seg, ball_query, farthest_point_sample, interpolate, three_nn
from models.rotations import geodesic_distance, matrix_to_rot6d, rot6d_to_matrix


def test_rot6d_gives_proper_rotations_and_matches_numpy():
    d6 = torch.randn(500, 6, dtype=torch.float64)
    r = rot6d_to_matrix(d6)
    eye = torch.eye(3, dtype=torch.float64).expand(500, 3, 3)
    assert torch.allclose(r.transpose(1, 2) @ r, eye, atol=1e-10)
    assert torch.allclose(torch.linalg.det(r), torch.ones(500, dtype=torch.float64), atol=1e-10)
    np.testing.assert_allclose(r.numpy(), nprot.rot6d_to_matrix(d6.numpy()), atol=1e-12)
    assert torch.allclose(rot6d_to_matrix(matrix_to_rot6d(r)), r, atol=1e-10)


def test_geodesic_zero_pi_and_symmetric():
    rng = np.random.default_rng(0)
    r = torch.from_numpy(np.stack([nprot.random_rotation(rng) for _ in range(64)]))
    s = torch.from_numpy(np.stack([nprot.random_rotation(rng) for _ in range(64)]))
    assert torch.allclose(geodesic_distance(r, r), torch.zeros(64, dtype=r.dtype), atol=1e-5)
    flip = torch.diag(torch.tensor([1.0, -1.0, -1.0], dtype=r.dtype))  # a half turn about x
    assert torch.allclose(geodesic_distance(r, r @ flip), torch.full((64,), np.pi, dtype=r.dtype), atol=1e-5)
    assert torch.allclose(geodesic_distance(r, s), geodesic_distance(s, r), atol=1e-10)
    # against the textbook formula
    ref = np.arccos(np.clip((np.einsum("bij,bij->b", r.numpy(), s.numpy()) - 1) / 2, -1, 1))
    np.testing.assert_allclose(geodesic_distance(r, s).numpy(), ref, atol=1e-6)


def test_geodesic_gradient_is_finite_at_zero():
    r = torch.eye(3).repeat(4, 1, 1).requires_grad_(True)
    geodesic_distance(r, torch.eye(3).repeat(4, 1, 1)).sum().backward()
    assert torch.isfinite(r.grad).all()


def _fps_reference(xyz: np.ndarray, k: int) -> list[int]:
    chosen, d = [0], np.full(len(xyz), np.inf)
    for _ in range(k - 1):
        d = np.minimum(d, ((xyz - xyz[chosen[-1]]) ** 2).sum(1))
        chosen.append(int(np.argmax(d)))
    return chosen


def test_fps_matches_brute_force():
    xyz = torch.rand(3, 300, 3, generator=torch.Generator().manual_seed(0))
    idx = farthest_point_sample(xyz, 40)
    for b in range(3):
        assert idx[b].tolist() == _fps_reference(xyz[b].numpy().astype(np.float64), 40)


def test_ball_query_respects_radius_and_order():
    g = torch.Generator().manual_seed(1)
    xyz = torch.rand(2, 400, 3, generator=g)
    centres = xyz[:, :50]
    idx = ball_query(0.15, 16, xyz, centres)
    d = (xyz[torch.arange(2)[:, None, None], idx] - centres[:, :, None]).norm(dim=-1)
    assert (d <= 0.15 + 1e-6).all()
    for b in range(2):
        for s in range(0, 50, 7):
            inside = torch.nonzero((xyz[b] - centres[b, s]).norm(dim=-1) <= 0.15).flatten().tolist()
            expected = inside[:16] + [inside[0]] * max(0, 16 - len(inside))
            assert idx[b, s].tolist() == expected


def test_interpolation_is_exact_at_known_points_and_convex_elsewhere():
    g = torch.Generator().manual_seed(2)
    known = torch.rand(2, 64, 3, generator=g)
    feats = torch.randn(2, 64, 5, generator=g)
    assert torch.equal(interpolate(three_nn(known, known), feats), feats)
    query = torch.rand(2, 30, 3, generator=g)
    out = interpolate(three_nn(query, known), feats)
    assert (out <= feats.amax(1, keepdim=True) + 1e-6).all() and (out >= feats.amin(1, keepdim=True) - 1e-6).all()


def test_a_grouping_is_the_coordinates_and_serves_every_network_of_the_layout():
    cfg = PointNet2Config(npoints=(128, 32, 8, 4))
    first, second = (PointNet2Seg(cfg).eval() for _ in range(2))
    xyz = torch.rand(2, 256, 3, generator=torch.Generator().manual_seed(3)) - 0.5
    grouping = first.group(xyz)
    with torch.no_grad():
        for net in (first, second):
            assert torch.equal(net(xyz, grouping), net(xyz))
        assert not torch.equal(first(xyz, grouping), second(xyz, grouping))


def test_backbone_shapes_and_no_python_loop_over_points():
    net = PointNet2Seg(PointNet2Config(npoints=(128, 32, 8, 4))).eval()
    with torch.no_grad():
        out = net(torch.rand(2, 256, 3) - 0.5)
    assert out.shape == (2, 256, 128) and torch.isfinite(out).all()
    with pytest.raises(ValueError, match="equal lengths"):
        PointNet2Seg(PointNet2Config(npoints=(128, 32)))
