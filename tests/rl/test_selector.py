"""The learned frontier selector's model and its masked categorical: order invariance,
padding never chosen, and the distribution against torch.distributions on masked
logits."""

import pytest
import torch
from tensordict import TensorDict

from toolkit.rl.distributions import MaskedCategoricalDistribution
from toolkit.rl.selector import CANDIDATES, DECISION, MASK, CandidateSelector

torch.manual_seed(0)
K, F, G, N = 6, 5, 3, 4
GROUPS = {"actor": [CANDIDATES, MASK, DECISION], "critic": [CANDIDATES, MASK, DECISION]}
DIST = {"class_name": "toolkit.rl.distributions:MaskedCategoricalDistribution", "num_candidates": K}


def observations(n=N, real=(6, 3, 1, 4)):
    mask = torch.zeros(n, K)
    for i, r in enumerate(real[:n]):
        mask[i, :r] = 1.0
    return TensorDict({CANDIDATES: torch.randn(n, K, F), MASK: mask, DECISION: torch.randn(n, G)}, batch_size=[n])


def models(**kw):
    obs = observations()
    actor = CandidateSelector(obs, GROUPS, "actor", 1, distribution_cfg=DIST, **kw).eval()
    critic = CandidateSelector(obs, GROUPS, "critic", 1, **kw).eval()
    return actor, critic


def test_masked_categorical_equals_torch_on_masked_logits():
    d = MaskedCategoricalDistribution(1, K)
    logits = torch.randn(N, K)
    mask = observations()[MASK]
    d.update(torch.cat([logits, mask], dim=-1))
    ref = torch.distributions.Categorical(logits=logits.masked_fill(mask == 0, float("-inf")))  # the textbook mask
    idx = torch.tensor([[0.0], [2.0], [0.0], [3.0]])
    assert torch.allclose(d.log_prob(idx), ref.log_prob(idx.squeeze(-1).long()))
    assert torch.allclose(d.entropy, ref.entropy()) and torch.isfinite(d.entropy).all()
    # one real candidate: probability 1, entropy 0; by hand for row 1 (3 real)
    assert d.entropy[2].item() == pytest.approx(0.0, abs=1e-7) and d.log_prob(idx)[2].item() == pytest.approx(0.0)
    z = logits[1, :3]
    assert d.log_prob(idx)[1].item() == pytest.approx((z[2] - torch.logsumexp(z, 0)).item(), abs=1e-6)
    # padding is never sampled nor chosen
    for _ in range(50):
        s = d.sample().squeeze(-1).long()
        assert (mask[torch.arange(N), s] == 1).all()
    masked_best = torch.cat([logits, mask], dim=-1)
    masked_best[:, K - 1] = 100.0  # a huge logit on a padded slot of rows 1..3
    assert d.deterministic_output(masked_best).squeeze(-1).tolist() == [K - 1, 0 + logits[1, :3].argmax().item(), 0,
                                                                        logits[3, :4].argmax().item()]
    # KL of a distribution with itself is 0, finite with padding
    kl = d.kl_divergence(d.params, d.params)
    assert torch.allclose(kl, torch.zeros(N), atol=1e-6)


def test_the_selector_is_the_same_function_of_its_candidates_in_any_order():
    actor, critic = models()
    obs = observations(real=(6, 6, 6, 6))
    perm = torch.randperm(K)
    shuffled = obs.clone()
    shuffled[CANDIDATES] = obs[CANDIDATES][:, perm]
    shuffled[MASK] = obs[MASK][:, perm]
    with torch.no_grad():
        a, b = actor.scores(obs)[:, :K], actor.scores(shuffled)[:, :K]
        assert torch.allclose(a[:, perm], b, atol=1e-5)  # logits permute with the candidates
        assert torch.allclose(critic(obs), critic(shuffled), atol=1e-5)  # the value does not change
        chosen = actor(obs).squeeze(-1).long()
        assert torch.equal(perm[actor(shuffled).squeeze(-1).long()], chosen)


def test_padding_does_not_reach_the_real_candidates():
    actor, critic = models()
    obs = observations()
    other = obs.clone()
    other[CANDIDATES] = torch.where(obs[MASK][..., None] > 0.5, obs[CANDIDATES], torch.randn(N, K, F) * 100)
    with torch.no_grad():
        real = obs[MASK] > 0.5
        assert torch.allclose(actor.scores(obs)[:, :K][real], actor.scores(other)[:, :K][real], atol=1e-4)
        assert torch.allclose(critic(obs), critic(other), atol=1e-4)


def test_ppo_style_use_and_export():
    actor, critic = models(obs_normalization=True)
    obs = observations()
    actor.update_normalization(obs)
    actions = actor(obs, stochastic_output=True)
    lp = actor.get_output_log_prob(actions)
    assert lp.shape == (N,) and (lp <= 0).all() and torch.isfinite(actor.output_entropy).all()
    assert critic(obs).shape == (N, 1)
    assert all(torch.isfinite(p).all() for p in actor.output_distribution_params)
    export = actor.as_onnx().eval()
    with torch.no_grad():
        assert torch.equal(export(obs[CANDIDATES], obs[MASK], obs[DECISION]), actor(obs))
        # any number of candidates: the first 3 only
        few = export(obs[CANDIDATES][:, :3], obs[MASK][:, :3], obs[DECISION])
        assert (few < 3).all()


def test_the_written_out_attention_layer_is_torchs_encoder_layer():
    from toolkit.rl.selector import SetAttentionLayer

    torch.manual_seed(0)
    ours = SetAttentionLayer(16, 4)
    ref = torch.nn.TransformerEncoderLayer(16, 4, dim_feedforward=32, dropout=0.0, batch_first=True, norm_first=True)
    ref.load_state_dict(ours.state_dict())  # the same parameters under the same names
    x = torch.randn(5, 7, 16)
    pad = torch.rand(5, 7) < 0.3
    pad[:, 0] = False
    with torch.no_grad():
        want = ref.train()(x, src_key_padding_mask=pad)  # the slow path, padding kept
        got = ours(x, pad)
    assert torch.allclose(got, want, atol=1e-5)


def test_smoothed_cross_entropy_spreads_the_target_over_real_candidates_only():
    from toolkit.rl.distributions import MaskedCategoricalDistribution
    from toolkit.rl.selector_bc import smoothed_cross_entropy

    raw = torch.tensor([[1.0, 2.0, 0.5, 9.0], [0.0, 0.0, 0.0, 0.0]])
    mask = torch.tensor([[1.0, 1.0, 1.0, 0.0], [1.0, 1.0, 0.0, 0.0]])
    logits = MaskedCategoricalDistribution.masked_logits(torch.cat([raw, mask], -1))
    target = torch.tensor([1, 0])
    # by hand: row 0 wants 0.8 on candidate 1 and 0.2 / 3 on each real one
    lp0 = torch.log_softmax(raw[0, :3], -1)
    want0 = -(0.8 * lp0[1] + 0.2 / 3 * lp0.sum())
    want1 = -(0.8 * torch.log(torch.tensor(0.5)) + 0.2 / 2 * 2 * torch.log(torch.tensor(0.5)))
    got = smoothed_cross_entropy(logits, mask, target, 0.2)
    assert torch.isclose(got, (want0 + want1) / 2)
    assert torch.isclose(smoothed_cross_entropy(logits, mask, target, 0.0),
                         torch.nn.functional.cross_entropy(logits, target))
