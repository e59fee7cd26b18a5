"""Guards of the correction network's file round trip (dac.correction.network): the device
a loaded network lands on, whatever device wrote it."""

from __future__ import annotations

import pytest
import torch
import torch.serialization

from dac.correction.network import CorrectionNet, load_network, save_network


def test_load_network_puts_the_net_on_the_requested_device(tmp_path):
    """load_network(path, device) returns a network whose every parameter is on `device`
    (the meta device stands in for a GPU, so this runs on any machine)."""
    save_network(CorrectionNet(hidden=(8, 4)), tmp_path / "n.pt", {"complete": True})
    net, extra = load_network(tmp_path / "n.pt", "meta")
    assert extra == {"complete": True}
    assert {p.device for p in net.parameters()} == {torch.device("meta")}
    assert not net.training


def test_network_written_on_a_gpu_loads_on_a_cpu_only_machine(tmp_path, monkeypatch):
    """A network file whose tensors were saved from a CUDA device (as a GPU training writes
    it) loads on a machine without CUDA, with its weights intact. The file is made here by
    tagging every storage "cuda:0" while saving, and CUDA is hidden while loading."""
    net = CorrectionNet(hidden=(8, 4))
    registry = torch.serialization._package_registry
    with monkeypatch.context() as m:
        m.setattr(torch.serialization, "_package_registry",
                  [(0, lambda storage: "cuda:0", lambda storage, location: None)] + registry)
        save_network(net, tmp_path / "gpu.pt", {"complete": True})
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(RuntimeError, match="CUDA"):    # the file really is CUDA-tagged
        torch.load(tmp_path / "gpu.pt", weights_only=False)
    back, _ = load_network(tmp_path / "gpu.pt", "cpu")
    x = torch.rand(5, 23)
    assert {p.device for p in back.parameters()} == {torch.device("cpu")}
    assert torch.equal(back(x), net.eval()(x))


# -- survivors of the second sampled mutmut run (seed 1) ---------------------------------------

def test_network_metadata_with_numpy_numbers_round_trips(tmp_path):
    """save_network stores "any metadata": numbers that come out of numpy (np.float64,
    np.int64) in `extra` load back equal (the file is read as a full pickle, not only
    tensors)."""
    import numpy as np

    extra = {"complete": True, "wall_s": np.float64(2.5), "steps": np.int64(400)}
    save_network(CorrectionNet(hidden=(8,)), tmp_path / "n.pt", extra)
    _, back = load_network(tmp_path / "n.pt")
    assert back == extra


def test_dueling_output_is_value_plus_centred_advantage():
    """Dueling head by hand: advantage weights zero with biases 1..6, value bias 10, so every
    input gives Q = 10 + (b - mean b) = 7.5, 8.5, ..., 12.5; the mean over actions is V."""
    net = CorrectionNet(hidden=(4,), dueling=True)
    with torch.no_grad():
        net.advantage.weight.zero_()
        net.advantage.bias.copy_(torch.arange(1.0, 7.0))
        net.value.weight.zero_()
        net.value.bias.fill_(10.0)
    out = net(torch.rand(3, 23))
    torch.testing.assert_close(out, torch.tensor([7.5, 8.5, 9.5, 10.5, 11.5, 12.5]).expand(3, 6))


def test_network_accepts_unbatched_and_nested_batches():
    """Like nn.Linear, the network maps one observation (23,) to its row (6,) and a batch of
    any leading shape row by row: a (2, 5, 23) batch gives the rows of the flat (10, 23)."""
    net = CorrectionNet(hidden=(8, 4), dueling=True)
    x = torch.rand(2, 5, 23)
    flat = net(x.reshape(10, 23))
    torch.testing.assert_close(net(x[1, 2]), flat[7])
    torch.testing.assert_close(net(x), flat.reshape(2, 5, 6))


@pytest.mark.parametrize("dueling", [True, False])
def test_forward_is_its_modules_composition_bit_for_bit(dueling):
    """The forward calls the layers' operations directly; it gives, bit for bit, what
    calling the modules does (the trunk's Linear and ReLU in turn, then the head), so the
    networks trained before it are the networks trained now."""
    torch.manual_seed(3)
    net = CorrectionNet(dueling=dueling)
    x = torch.rand(300, 23)
    z = net.trunk(x)
    if dueling:
        adv = net.advantage(z)
        want = net.value(z) + adv - adv.mean(dim=-1, keepdim=True)
    else:
        want = net.head(z)
    got = net(x)
    assert got.shape == (300, 6) and torch.equal(got, want)
    # the gradients too
    want.sum().backward()
    g_want = [p.grad.clone() for p in net.parameters()]
    net.zero_grad()
    net(x).sum().backward()
    assert all(torch.equal(p.grad, g) for p, g in zip(net.parameters(), g_want, strict=True))
