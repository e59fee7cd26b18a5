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
