"""The correction network delta(s, a; theta) and the corrected value of SPEC section 3.

    Q(s, a) = (1 - w_c) * Q_lo(s, a) + w_c * delta(s, a; theta)

with Q_lo the max-min fusion of the pairwise Q rows over the intruders in the network state.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dac.cas.encoding import OBS_DIM
from dac.table.mdp import N_ACTIONS


class CorrectionNet(nn.Module):
    """ReLU MLP from the 23-value input to 6 corrections, optionally with a dueling head."""

    def __init__(self, obs_dim: int = OBS_DIM, n_actions: int = N_ACTIONS,
                 hidden: tuple[int, ...] = (64, 32, 32, 32, 32), dueling: bool = True):
        super().__init__()
        self.arch = {"obs_dim": int(obs_dim), "n_actions": int(n_actions),
                     "hidden": [int(h) for h in hidden], "dueling": bool(dueling)}
        layers, width = [], obs_dim
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        self.trunk = nn.Sequential(*layers)
        self._linears = tuple(m for m in self.trunk if isinstance(m, nn.Linear))
        self.dueling = dueling
        if dueling:
            self.value = nn.Linear(width, 1)
            self.advantage = nn.Linear(width, n_actions)
        else:
            self.head = nn.Linear(width, n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        # the layers' own operations (F.linear, torch.relu), called directly: calling each
        # nn.Module costs more than its matmul at these widths (the same results, bit for bit)
        z = obs
        for layer in self._linears:
            z = torch.relu(F.linear(z, layer.weight, layer.bias))
        if not self.dueling:
            return F.linear(z, self.head.weight, self.head.bias)
        adv = F.linear(z, self.advantage.weight, self.advantage.bias)
        return F.linear(z, self.value.weight, self.value.bias) + adv - adv.mean(dim=-1,
                                                                              keepdim=True)


    def export_arrays(self) -> tuple:
        """The weights as float32 numpy arrays for `dac.correction.kernels.mlp_forward`
        (copied: later training does not change them): (trunk weights transposed (in, out),
        trunk biases, head weight transposed, head bias, dueling), the dueling head as one
        matrix of the value column then the advantages."""
        def arr(t):
            return np.ascontiguousarray(t.detach().cpu().numpy(), dtype=np.float32).copy()

        weights = tuple(arr(layer.weight.T) for layer in self._linears)
        biases = tuple(arr(layer.bias) for layer in self._linears)
        if self.dueling:
            head_w = arr(torch.cat([self.value.weight, self.advantage.weight]).T)
            head_b = arr(torch.cat([self.value.bias, self.advantage.bias]))
        else:
            head_w, head_b = arr(self.head.weight.T), arr(self.head.bias)
        return weights, biases, head_w, head_b, bool(self.dueling)


# what the network is trained on (correction.target): the weighted sum
# (1 - w_c) Q_lo + w_c delta (dac's default; the authors' train.sh) | the plain sum
# Q_lo + delta (the authors' default, train.jl weighted_correction_sum=false; graph.jl
# additive_correction)
TARGETS = ("weighted", "sum")


def corrected_q(net: nn.Module, obs: torch.Tensor, q_lo: torch.Tensor, w_c: float,
                target: str = "weighted") -> torch.Tensor:
    """The corrected action values (n, 6): (1 - w_c) * Q_lo + w_c * delta(obs) ("weighted")
    or Q_lo + delta(obs) ("sum", w_c unused)."""
    if target == "sum":
        return q_lo + net(obs)
    return (1.0 - w_c) * q_lo + w_c * net(obs)


def save_network(net: CorrectionNet, path, extra: dict | None = None) -> None:
    """Write the network (architecture + weights + any metadata) with torch.save."""
    payload = {"arch": net.arch, "state_dict": net.state_dict(), "extra": extra or {}}
    torch.save(payload, path)


def load_network(path, device: str = "cpu") -> tuple[CorrectionNet, dict]:
    """Read a network written by `save_network`; returns (net in eval mode, metadata)."""
    payload = torch.load(path, map_location=device, weights_only=False)
    arch = payload["arch"]
    net = CorrectionNet(arch["obs_dim"], arch["n_actions"], tuple(arch["hidden"]),
                        arch["dueling"]).to(device)
    net.load_state_dict(payload["state_dict"])
    net.eval()
    return net, payload.get("extra", {})
