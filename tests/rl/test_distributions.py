"""The categorical distribution against torch.distributions, and the model pieces
against their PyTorch references."""

import torch
from tensordict import TensorDict

from toolkit.rl.distributions import CategoricalDistribution
from toolkit.rl.models import CircularConv1d, ExportModel, SearchModel


def test_categorical_matches_torch():
    torch.manual_seed(0)
    logits = torch.randn(64, 7)
    d = CategoricalDistribution(1, 7)
    d.update(logits)
    ref = torch.distributions.Categorical(logits=logits)
    actions = torch.randint(0, 7, (64, 1)).float()
    assert torch.allclose(d.log_prob(actions), ref.log_prob(actions[:, 0].long()))
    assert torch.allclose(d.entropy, ref.entropy())
    other = torch.randn(64, 7)
    kl = d.kl_divergence((logits,), (other,))
    assert torch.allclose(kl, torch.distributions.kl_divergence(ref, torch.distributions.Categorical(logits=other)))
    assert torch.equal(d.deterministic_output(logits), logits.argmax(-1, keepdim=True).float())
    # samples are float indices [N, 1] drawn with the right frequencies
    d.update(torch.log(torch.tensor([[0.7, 0.1, 0.1, 0.1, 0, 0, 0]]).expand(20000, 7)))
    s = d.sample()
    assert s.shape == (20000, 1) and s.dtype == torch.float32
    freq = torch.bincount(s[:, 0].long(), minlength=7).float() / 20000
    assert abs(freq[0] - 0.7) < 0.02 and freq[4:].sum() == 0
    # mean and spread of the index (for logging)
    p = torch.tensor([[0.5, 0.5, 0, 0, 0, 0, 0]])
    d.update(torch.log(p))
    assert torch.allclose(d.mean, torch.tensor([[0.5]])) and torch.allclose(d.std, torch.tensor([[0.5]]))


def test_circular_conv_equals_pytorch_conv():
    for c_in, c_out, k, stride, length in [(1, 8, 5, 2, 36), (8, 16, 3, 2, 18), (2, 3, 3, 1, 7), (1, 4, 5, 2, 180)]:
        m = CircularConv1d(c_in, c_out, k, stride, length)
        ref = torch.nn.Conv1d(c_in, c_out, k, stride, padding=k // 2, padding_mode="circular")
        ref.weight.data.copy_(m.weight.data)
        ref.bias.data.copy_(m.bias.data)
        x = torch.randn(5, c_in, length)
        assert torch.allclose(m(x.flatten(1)), ref(x).flatten(1), atol=1e-5)
        assert m.output_dim == ref(x).flatten(1).shape[1]


def obs(n=6, beams=16, c=4, s=8):
    return TensorDict({"lidar": torch.rand(n, beams), "crops": torch.rand(n, c, s, s), "state": torch.rand(n, 3)},
                      batch_size=[n])


def test_search_model_shapes_and_export():
    o = obs()
    groups = {"actor": ["lidar", "crops", "state"], "critic": ["lidar", "crops", "state"]}
    for encoder in ("mlp", "cnn", "none"):
        actor = SearchModel(o, groups, "actor", 2, distribution_cfg={"class_name": "BetaDistribution"},
                            crop_encoder=encoder, obs_normalization=True)
        critic = SearchModel(o, groups, "critic", 1, crop_encoder=encoder)
        a = actor(o)
        assert a.shape == (6, 2) and ((a > -1) & (a < 1)).all()
        assert critic(o).shape == (6, 1)
        exported = ExportModel(actor).eval()
        assert torch.allclose(exported(o["lidar"], o["crops"], o["state"]), a, atol=1e-6)
    # without the crop group (crop_size 0)
    no_crops = TensorDict({"lidar": torch.rand(3, 16), "state": torch.rand(3, 3)}, batch_size=[3])
    m = SearchModel(no_crops, {"actor": ["lidar", "state"]}, "actor", 1,
                    distribution_cfg={"class_name": "toolkit.rl.distributions:CategoricalDistribution"})
    assert m(no_crops).shape == (3, 1)
