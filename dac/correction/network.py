"""The correction network delta(s, a; theta) and the corrected value of SPEC section 3.

    Q(s, a) = (1 - w_c) * Q_lo(s, a) + w_c * delta(s, a; theta)

with Q_lo the max-min fusion of the pairwise Q rows over the intruders in the network state.

Two networks (`correction.dqn.network`): `CorrectionNet`, the paper's MLP over the 23-value
input (`mlp`), and `AttentionCorrectionNet` (`attention`, beyond the paper: issue 37), a
permutation-invariant encoder over the K slots of the attention encoding.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dac.cas.encoding import DEST_DIM, OBS_DIM, SLOT_DIM
from dac.core.config import ConfigError, require
from dac.table.mdp import N_ACTIONS

# correction.dqn.network: mlp (the paper's, CorrectionNet) | attention (AttentionCorrectionNet,
# only on the attention encoding: its input carries the slots' presence flags)
NETWORKS = ("mlp", "attention")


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


def _dueling(z: torch.Tensor, value: nn.Linear, advantage: nn.Linear) -> torch.Tensor:
    adv = F.linear(z, advantage.weight, advantage.bias)
    return F.linear(z, value.weight, value.bias) + adv - adv.mean(dim=-1, keepdim=True)


class AttentionCorrectionNet(nn.Module):
    """Permutation-invariant correction network over the K slots of the attention encoding.

    Input (n, 6 K + 3): K x 5 scaled slot states, K presence flags, 3 destination features
    (`dac.cas.encoding.Encoder.encode`). Each present intruder is embedded by a ReLU MLP
    (5 -> embed -> embed); `heads` attention heads pool the embeddings, their query a
    learned vector plus a linear function of the destination features, their softmax over
    the present slots only; the pooled vector (embed), the destination features and the
    fraction of slots filled feed a ReLU MLP (`hidden`) and the dueling head of
    `CorrectionNet`. An ownship with no intruder pools zeros (finite output); an absent
    slot's values never reach the output.
    """

    def __init__(self, n_slots: int = 16, n_actions: int = N_ACTIONS, embed: int = 32,
                 heads: int = 4, hidden: tuple[int, ...] = (64, 32), dueling: bool = True):
        super().__init__()
        require(int(embed) % int(heads) == 0, "correction.dqn.heads",
                f"must divide correction.dqn.embed={embed}", heads)
        k, e = int(n_slots), int(embed)
        self.n_slots, self.embed, self.heads = k, e, int(heads)
        self.arch = {"network": "attention", "obs_dim": k * (SLOT_DIM + 1) + DEST_DIM,
                     "n_slots": k, "n_actions": int(n_actions), "embed": e,
                     "heads": int(heads), "hidden": [int(h) for h in hidden],
                     "dueling": bool(dueling)}
        self.phi = nn.Sequential(nn.Linear(SLOT_DIM, e), nn.ReLU(), nn.Linear(e, e), nn.ReLU())
        self.key = nn.Linear(e, e, bias=False)
        self.val = nn.Linear(e, e)
        self.query = nn.Parameter(torch.zeros(e))
        self.query_dest = nn.Linear(DEST_DIM, e)
        layers, width = [], e + DEST_DIM + 1
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        self.trunk = nn.Sequential(*layers)
        self.dueling = bool(dueling)
        if dueling:
            self.value = nn.Linear(width, 1)
            self.advantage = nn.Linear(width, n_actions)
        else:
            self.head = nn.Linear(width, n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        k, e, h = self.n_slots, self.embed, self.heads
        n = obs.shape[0]
        slots = obs[:, :k * SLOT_DIM].reshape(n, k, SLOT_DIM)
        present = obs[:, k * SLOT_DIM:k * (SLOT_DIM + 1)] > 0.5            # (n, K)
        dest = obs[:, k * (SLOT_DIM + 1):]                                 # (n, 3)
        z = self.phi(slots)
        keys = self.key(z).reshape(n, k, h, e // h)
        vals = self.val(z).reshape(n, k, h, e // h)
        q = (self.query + self.query_dest(dest)).reshape(n, 1, h, e // h)
        score = (keys * q).sum(-1) / math.sqrt(e // h)                     # (n, K, heads)
        mask = present[..., None]
        any_present = present.any(dim=1)[:, None, None]
        # softmax over the present slots (an absent slot's weight is exactly 0, so its values
        # reach nothing); a row with none (all -inf) scores zeros instead, and its weights
        # are then zeroed by the mask: it pools zeros, never NaN
        score = torch.where(mask, score, torch.full_like(score, -torch.inf))
        score = torch.where(any_present, score, torch.zeros_like(score))
        w = torch.softmax(score, dim=1) * mask
        pooled = (w[..., None] * vals).sum(dim=1).reshape(n, e)
        frac = present.sum(dim=1, keepdim=True).to(obs.dtype) / k
        z = self.trunk(torch.cat([pooled, dest, frac], dim=1))
        if not self.dueling:
            return self.head(z)
        return _dueling(z, self.value, self.advantage)

    def export_arrays(self) -> tuple:
        raise ConfigError("cas.forward=numba: the compiled forward is the MLP's "
                          "(correction.dqn.network=mlp); the attention network flies "
                          "cas.forward=torch (valid for this network: torch)")


def build_network(dqn, encoder=None) -> nn.Module:
    """The network of `correction.dqn` (`dqn.network`, default mlp) for the input of
    `encoder` (a `dac.cas.encoding.Encoder`; None: the paper's 23-value input)."""
    kind = str(dqn.get("network", "mlp"))
    require(kind in NETWORKS, "correction.dqn.network", f"must be one of {', '.join(NETWORKS)}",
            kind)
    obs_dim = OBS_DIM if encoder is None else encoder.obs_dim
    if kind == "mlp":
        return CorrectionNet(obs_dim, hidden=tuple(dqn.hidden), dueling=bool(dqn.dueling))
    scheme = "closest" if encoder is None else encoder.scheme
    require(encoder is not None and encoder.has_flags, "correction.dqn.network",
            f"attention needs correction.encoding=attention (its input carries the presence "
            f"flags); the {scheme} encoding takes: mlp", kind)
    return AttentionCorrectionNet(encoder.n_slots, N_ACTIONS, int(dqn.embed), int(dqn.heads),
                                  tuple(dqn.hidden), bool(dqn.dueling))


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


def save_network(net: nn.Module, path, extra: dict | None = None) -> None:
    """Write the network (architecture + weights + any metadata) with torch.save."""
    payload = {"arch": net.arch, "state_dict": net.state_dict(), "extra": extra or {}}
    torch.save(payload, path)


def load_network(path, device: str = "cpu") -> tuple[nn.Module, dict]:
    """Read a network written by `save_network`; returns (net in eval mode, metadata). The
    class is the stored arch's `network` (an MLP's arch has none)."""
    payload = torch.load(path, map_location=device, weights_only=False)
    arch = payload["arch"]
    if arch.get("network", "mlp") == "attention":
        net = AttentionCorrectionNet(arch["n_slots"], arch["n_actions"], arch["embed"],
                                     arch["heads"], tuple(arch["hidden"]),
                                     arch["dueling"]).to(device)
    else:
        net = CorrectionNet(arch["obs_dim"], arch["n_actions"], tuple(arch["hidden"]),
                            arch["dueling"]).to(device)
    net.load_state_dict(payload["state_dict"])
    net.eval()
    return net, payload.get("extra", {})
