"""Adam and its cosine learning-rate schedule, as torch.optim computes them, for bco's training.

Written out because torch.optim.Optimizer imports torch._dynamo on its first use, which costs
each training command about as long again as importing torch, and passes every step through
compiler and profiler hooks; bco's models are small enough that a step's fixed cost is most of
its time. tests/test_learning.py holds both to torch.optim's bits.
"""

from __future__ import annotations

import math

import torch
from torch import nn

ADAM_BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8


class Adam:
    """torch.optim.Adam's update (no weight decay, no amsgrad), op for op: the same bytes."""

    def __init__(self, params: list[nn.Parameter], lr: float) -> None:
        self.params = params
        self.lr = lr
        self._exp_avg = [torch.zeros_like(p) for p in params]
        self._exp_avg_sq = [torch.zeros_like(p) for p in params]
        self._steps = [0] * len(params)  # per parameter, as torch's state["step"]
        self._beta2, self._eps = _float32(ADAM_BETAS[1]), _float32(ADAM_EPS)

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        beta1, beta2 = ADAM_BETAS
        # torch skips a parameter without a gradient, its step count too.
        live = [i for i, p in enumerate(self.params) if p.grad is not None]
        for i in live:
            self._steps[i] += 1
        for step, group in _by_step(live, self._steps):
            params = [self.params[i] for i in group]
            grads = [p.grad for p in params]
            exp_avg = [self._exp_avg[i] for i in group]
            exp_avg_sq = [self._exp_avg_sq[i] for i in group]
            # torch's single-tensor Adam op for op, each op over the list at once: on CPU a
            # _foreach_ op runs the same per-tensor kernel on each tensor (the same bits), in
            # one call instead of one per tensor, which is most of a small model's step.
            # The multiplier, divisor and addend go in as float32 tensors: a Python number is
            # cast to float32 for each tensor in turn (the same value, one cast per tensor).
            torch._foreach_lerp_(exp_avg, grads, 1 - beta1)
            torch._foreach_mul_(exp_avg_sq, self._beta2)
            torch._foreach_addcmul_(exp_avg_sq, grads, grads, value=1 - beta2)
            step_size = self.lr / (1 - beta1**step)
            denom = torch._foreach_sqrt(exp_avg_sq)
            torch._foreach_div_(denom, _float32((1 - beta2**step) ** 0.5))
            torch._foreach_add_(denom, self._eps)
            torch._foreach_addcdiv_(params, exp_avg, denom, value=-step_size)


def _float32(value: float) -> torch.Tensor:
    return torch.tensor(value, dtype=torch.float32)


def _by_step(indices: list[int], steps: list[int]) -> list[tuple[float, list[int]]]:
    """The parameters `indices` grouped by their step count (one group unless some step
    was skipped for want of a gradient)."""
    groups: dict[int, list[int]] = {}
    for i in indices:
        groups.setdefault(steps[i], []).append(i)
    return [(float(step), group) for step, group in groups.items()]


class CosineAnnealing:
    """torch.optim.lr_scheduler.CosineAnnealingLR (eta_min 0) on an `Adam`: its recursive
    update, so the same learning rates to the last bit. Stepped after each optimizer step."""

    def __init__(self, opt: Adam, t_max: int) -> None:
        self.opt, self.t_max, self.base_lr, self.last_step = opt, t_max, opt.lr, 0

    def step(self) -> None:
        self.last_step += 1
        t, n = self.last_step, self.t_max
        if (t - 1 - n) % (2 * n) == 0:  # past the end: torch's restart branch
            self.opt.lr = self.opt.lr + self.base_lr * (1 - math.cos(math.pi / n)) / 2
        else:
            ratio = (1 + math.cos(math.pi * t / n)) / (1 + math.cos(math.pi * (t - 1) / n))
            self.opt.lr = ratio * (self.opt.lr - 0.0) + 0.0
