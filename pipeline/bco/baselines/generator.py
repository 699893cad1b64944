"""The adversarial baselines' generator: sb3-contrib's TRPO with a cheaper Fisher-vector product.

TRPO's conjugate-gradient step multiplies by the Hessian of the mean KL between the old and the
new policy, up to 26 times per update. sb3-contrib differentiates the KL's gradient a second
time (double backward through the network). For a diagonal Gaussian policy with a
state-independent log std, as the domains' MlpPolicy is, that Hessian at the old policy is the
Fisher matrix, known in closed form: J^T diag(1 / sigma^2) J / (N d) for the mean's parameters
(J the Jacobian of the N x d action means) and 2 / d for each log std, no cross terms (d: the KL
is sb3's mean over action dimensions too). So one forward-mode pass (J v) and one backward pass
(J^T u) through the mean network give the same product, from activations computed once per
update. They are written out here for the MLP (Linear layers, ReLU or tanh): torch.func's
`linearize` traces the network anew each update (about as long as ten products here) and `jvp`
repeats the forward in every product. tests/test_adversarial.py checks the product against
sb3-contrib's own to float32 rounding. Other policies (discrete actions, gSDE, sub-sampling,
other layers) keep sb3-contrib's product. The value function's Adam runs on torch's foreach
kernels (the same arithmetic: the same bytes), and each update with the closed-form product on
`UPDATE_THREADS` threads.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_FISHER_TRPO: type | None = None
UPDATE_THREADS = 2
"""torch threads of each TRPO update with the closed-form product (rollouts keep
bco.threads' count): fixed, so the bytes do not depend on the machine."""


def fisher_trpo() -> type:
    """The TRPO subclass (built on first use: sb3-contrib is imported only by those who train)."""
    global _FISHER_TRPO
    if _FISHER_TRPO is None:
        from sb3_contrib import TRPO

        class FisherTRPO(TRPO):  # type: ignore[misc]
            """sb3-contrib's TRPO; its Hessian-vector product is `FisherProduct`'s where exact."""

            def _setup_model(self) -> None:
                super()._setup_model()
                self._fisher = FisherProduct(self)
                # The value function's 320 Adam steps per update: one fused call per step
                # instead of one per tensor (the same arithmetic: the same bytes, measured)
                for group in self.policy.optimizer.param_groups:
                    group["foreach"] = True

            def train(self) -> None:
                # The closed-form products' full-rollout matmuls gain from a second core
                # (scripts/benchmark_adversarial.py --threads 1,2 measures it), the rollouts'
                # batch-of-2 forwards do not. A fixed count, as bco.threads' rule asks, so a
                # machine's core count does not change the bytes; where sb3-contrib's product
                # stays (discrete actions) so does its one thread, and every earlier result.
                import torch

                if not self._fisher.applies():
                    return super().train()
                threads = torch.get_num_threads()
                torch.set_num_threads(UPDATE_THREADS)
                try:
                    super().train()
                finally:
                    torch.set_num_threads(threads)

            def hessian_vector_product(
                self, params: list[Any], grad_kl: Any, vector: Any, retain_graph: bool = True
            ) -> Any:
                if not self._fisher.applies():
                    return super().hessian_vector_product(params, grad_kl, vector, retain_graph)
                return self._fisher(params, grad_kl, vector)

        _FISHER_TRPO = FisherTRPO
    return _FISHER_TRPO


class FisherProduct:
    """F v (plus TRPO's damping) for the current update's policy and rollout."""

    def __init__(self, algo: Any) -> None:
        from stable_baselines3.common.distributions import DiagGaussianDistribution

        self.algo = algo
        self._update: Any = None  # the grad_kl tensor of the update the activations are for
        policy = algo.policy
        # Fixed once the model is set up, so decided here rather than at every product
        exact = (
            isinstance(policy.action_dist, DiagGaussianDistribution)
            and not policy.use_sde
            and algo.sub_sampling_factor == 1
        )
        self.layers = _mlp_layers(policy) if exact else None

    def applies(self) -> bool:
        """A diagonal Gaussian with a state-independent std, an MLP mean, the whole rollout."""
        return self.layers is not None

    def __call__(self, params: list[Any], grad_kl: Any, vector: Any) -> Any:
        import torch

        if self._update is not grad_kl:  # a new update: its policy's activations
            self._prepare(params)
            self._update = grad_kl
        v = [
            p.view(shape)
            for p, shape in zip(torch.split(vector, self.sizes), self.shapes, strict=True)
        ]
        with torch.no_grad():
            tangent = None  # J v, layer by layer
            for (linear, _), x, slope, (w, b) in zip(
                self.layers, self.inputs, self.slopes, self.at, strict=True
            ):
                dz = x @ v[w].T + v[b]
                if tangent is not None:
                    dz = dz + tangent @ linear.weight.T
                tangent = dz if slope is None else dz * slope
            grad = tangent * self.scale  # then J^T (that / sigma^2 / (N d)), backwards
            out: list[Any] = [None] * len(v)
            for k in range(len(self.layers) - 1, -1, -1):
                (linear, _), slope, (w, b) = self.layers[k], self.slopes[k], self.at[k]
                if slope is not None:
                    grad = grad * slope
                out[w], out[b] = (grad.T @ self.inputs[k]).reshape(-1), grad.sum(0)
                if k > 0:
                    grad = grad @ linear.weight
            out[self.log_std_at] = v[self.log_std_at].reshape(-1) * (2.0 / self.dims)
            return torch.cat(out) + self.algo.cg_damping * vector

    def _prepare(self, params: list[Any]) -> None:
        import torch

        policy = self.algo.policy
        layers = self.layers
        assert layers is not None
        position = {id(p): i for i, p in enumerate(params)}
        if len(params) != 2 * len(layers) + 1 or id(policy.log_std) not in position:
            raise RuntimeError("TRPO's actor parameters are not the MlpPolicy's mean and log std")
        self.log_std_at = position[id(policy.log_std)]
        self.at = [(position[id(lin.weight)], position[id(lin.bias)]) for lin, _ in layers]
        self.sizes = [p.numel() for p in params]
        self.shapes = [p.shape for p in params]
        # The update's batch is the whole rollout (the Fisher is a mean, so its order is moot)
        rollout = np.asarray(self.algo.rollout_buffer.observations)
        self.inputs, self.slopes = [], []
        with torch.no_grad():
            x = policy.extract_features(
                torch.as_tensor(rollout, device=policy.device), policy.pi_features_extractor
            )
            for linear, activation in layers:
                self.inputs.append(x)
                z = linear(x)
                if activation == "relu":
                    x = torch.relu(z)
                    self.slopes.append((z > 0).to(z.dtype))
                elif activation == "tanh":
                    x = torch.tanh(z)
                    self.slopes.append(1 - x * x)
                else:
                    x = z
                    self.slopes.append(None)
        self.dims = policy.log_std.numel()
        self.scale = torch.exp(-2 * policy.log_std.detach()) / (len(rollout) * self.dims)


def _mlp_layers(policy: Any) -> list[tuple[Any, str | None]] | None:
    """The mean network as (Linear, activation) pairs, or None if it is not such an MLP."""
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from torch import nn

    if not isinstance(policy.pi_features_extractor, FlattenExtractor):
        return None
    modules = [*policy.mlp_extractor.policy_net, policy.action_net]
    layers: list[tuple[Any, str | None]] = []
    for module in modules:
        if isinstance(module, nn.Linear):
            layers.append((module, None))
        elif layers and layers[-1][1] is None and isinstance(module, nn.ReLU | nn.Tanh):
            layers[-1] = (layers[-1][0], "relu" if isinstance(module, nn.ReLU) else "tanh")
        else:
            return None
    return layers if layers and layers[-1][0] is policy.action_net else None
