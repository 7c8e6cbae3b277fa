"""K independent MLPs evaluated as one: each layer a batched matmul over stacked weights.

Used by the fast learner (the four critics of dexr as one ensemble of four, the two actors as
one of two), by populations (K runs x those stacks) and by the intrinsic models. Layer k of
member m is exactly nn.Linear's x @ W.T + b with W = weight[m].T, so members import from and
export to the reference modules.
"""
from contextlib import contextmanager

import torch
from torch import nn


# A one-output layer (every critic's last) of a training batch is a multiply and a sum on
# the CPU in fp32: baddbmm's kernel for one output column runs 2-4x slower than that here,
# ~1.1x on a whole dexr update (docs/performance.md, "One-output layers"). Smaller batches
# (acting, evaluation), bf16 and other devices keep the baddbmm.
ONE_OUTPUT_MIN_BATCH = 64
ONE_OUTPUT_MODES = ('sum', 'baddbmm')
BF16_MATMUL_MODES = ('native', 'fp32')


def cpu_has_bf16_units():
    """Whether this CPU multiplies bf16 in hardware (AMX or AVX-512 BF16), as torch sees it."""
    try:
        return bool(torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported())
    except AttributeError:                  # a torch without these probes: assume it has them
        return True


class StackedLinear(nn.Module):
    """K independent linear layers: x [K, N, in] -> [K, N, out] in one baddbmm."""
    one_output_as_sum = True
    # Without bf16 units torch's CPU bf16 matmul is a scalar fallback, ~60x slower than fp32's
    # (AMD EPYC, AVX2; docs/performance.md). There a bf16 layer multiplies its bf16 operands
    # in fp32 (exact: a bf16 value is an fp32 one) and rounds the result to bf16 once, what a
    # bf16 unit computes (bf16 products, fp32 sums) up to the order of the sums.
    bf16_via_fp32 = not cpu_has_bf16_units()

    def __init__(self, k, in_dim, out_dim):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(k, in_dim, out_dim))
        self.bias = nn.Parameter(torch.empty(k, 1, out_dim))
        self.reset_members(range(k))

    @torch.no_grad()
    def reset_members(self, members, generator=None):
        """nn.Linear's default init, member by member, each from `generator` if given."""
        bound = 1.0 / self.weight.shape[1] ** 0.5
        for m in members:
            self.weight[m].uniform_(-bound, bound, generator=generator)
            self.bias[m].uniform_(-bound, bound, generator=generator)

    def forward(self, x, members=None, weights=None):
        w, b = weights if weights is not None else (self.weight, self.bias)
        if members is not None:
            w, b = w[members], b[members]
        if (self.one_output_as_sum and w.shape[2] == 1 and x.shape[1] >= ONE_OUTPUT_MIN_BATCH
                and w.dtype == torch.float32 and w.device.type == 'cpu'):
            return (x * w.transpose(1, 2)).sum(dim=2, keepdim=True) + b
        if w.dtype == torch.float32 and torch.compiler.is_compiling():
            # In a compiled graph (impl compiled) the bias add fuses into the kernel that
            # follows (ReLU, the loss); baddbmm would first copy the broadcast bias into its
            # output (docs/performance.md, "Fewer, larger graphs").
            return torch.bmm(x, w) + b
        if self.bf16_via_fp32 and w.dtype == torch.bfloat16 and w.device.type == 'cpu':
            return torch.baddbmm(b.float(), x.float(), w.float()).to(torch.bfloat16)
        return torch.baddbmm(b, x, w)


def bf16_matmul_mode():
    """What this process's bf16 layers do, for a benchmark's header."""
    return ('via fp32 (no bf16 units here: bf16 numbers at fp32 speed)'
            if StackedLinear.bf16_via_fp32 else 'native')


@contextmanager
def _stacked_linear_setting(name, value):
    before = getattr(StackedLinear, name)
    setattr(StackedLinear, name, value)
    try:
        yield
    finally:
        setattr(StackedLinear, name, before)


def bf16_matmuls(mode):
    """Within it, every bf16 layer on the CPU multiplies as `mode`: 'native' (torch's bf16
    kernels) or 'fp32' (bf16 operands multiplied in fp32, the result rounded to bf16; the
    default where the CPU has no bf16 units). The equivalence test compares the two."""
    if mode not in BF16_MATMUL_MODES:
        raise ValueError(f'unknown bf16 matmul mode {mode!r}; choose from {BF16_MATMUL_MODES}')
    return _stacked_linear_setting('bf16_via_fp32', mode == 'fp32')


def one_output(mode):
    """Within it, every one-output layer of this process computes as `mode`: 'sum' (the
    default) or 'baddbmm'. Benchmarks measure both, the equivalence test compares them."""
    if mode not in ONE_OUTPUT_MODES:
        raise ValueError(f'unknown one-output mode {mode!r}; choose from {ONE_OUTPUT_MODES}')
    return _stacked_linear_setting('one_output_as_sum', mode == 'sum')


class StackedMLP(nn.Module):
    """K MLPs of the same shape with ReLU between layers (networks.mlp, stacked)."""

    def __init__(self, k, in_dim, hidden, out_dim, layer_norm=None):
        """layer_norm: None, or [k] bool: the members with networks.mlp's LayerNorm (no gain
        or bias) after the first hidden layer (the actor remedy of issue 46)."""
        super().__init__()
        dims = [in_dim, *hidden, out_dim]
        self.layers = nn.ModuleList(StackedLinear(k, a, b) for a, b in zip(dims[:-1], dims[1:]))
        self.k = k
        self.norm_all = layer_norm is not None and bool(torch.as_tensor(layer_norm).all())
        # Not persistent: no state to save (the members' weights keep their shapes); a
        # buffer so that .to(device) moves it.
        self.register_buffer('norm_members', None if layer_norm is None or not hidden else
                             torch.as_tensor(layer_norm, dtype=torch.bool), persistent=False)

    def forward(self, x, members=None, weights=None, detach=False):
        """x [K, N, in] -> [K, N, out]; `weights` replaces the parameters (a low-precision
        copy: pairs of (weight, bias) per layer). detach: gradients reach x only, not the
        weights (the actor's pass through the critic: TD3 throws those away)."""
        if weights is None:
            weights = [(layer.weight, layer.bias) for layer in self.layers]
        if detach:
            weights = [(w.detach(), b.detach()) for w, b in weights]
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            x = layer(x, members, weights[i])
            if i == 0 and self.norm_members is not None:
                x = self._layer_norm(x, members)
            if i < last:
                x = torch.relu(x)
        return x

    def _layer_norm(self, x, members):
        normed = nn.functional.layer_norm(x, x.shape[-1:])
        if self.norm_all:
            return normed
        on = self.norm_members if members is None else self.norm_members[members]
        return torch.where(on[:, None, None], normed, x)

    def reset_members(self, members, generator=None):
        """Re-initialise the given members, layer by layer, from `generator` (one stream)."""
        for m in members:
            for layer in self.layers:
                layer.reset_members([m], generator)

    @torch.no_grad()
    def load_members(self, mlps, start=0):
        """Copy reference MLPs (nn.Sequential from networks.mlp) into members start, ..."""
        for m, seq in enumerate(mlps, start):
            linears = [mod for mod in seq if isinstance(mod, nn.Linear)]
            for layer, lin in zip(self.layers, linears):
                layer.weight[m].copy_(lin.weight.T)
                layer.bias[m, 0].copy_(lin.bias)

    @torch.no_grad()
    def export_member(self, m, seq):
        """Copy member m into a reference MLP (nn.Sequential from networks.mlp), in place."""
        linears = [mod for mod in seq if isinstance(mod, nn.Linear)]
        for layer, lin in zip(self.layers, linears):
            lin.weight.copy_(layer.weight[m].T)
            lin.bias.copy_(layer.bias[m, 0])


def stacked_forward(stack, params, x, members=None, dtype=torch.float32):
    """stack(x) on `params` (the stack's parameters in order, e.g. under torch.func), its
    matmuls in `dtype` (the fp32 values cast where they are used; fp32 results)."""
    if dtype != torch.float32:
        params, x = [p.to(dtype) for p in params], x.to(dtype)
    return stack(x, members, weights=list(zip(params[0::2], params[1::2]))).float()


class LowPrecisionCopy:
    """bf16 copies of a stack's weights, kept in step with the fp32 masters (--precision bf16).

    Forward passes run on the copies (bf16 matmuls, fp32 results); backward leaves bf16
    gradients on the copies, which push_grads() hands to the fp32 masters for the optimizer.
    refresh() after every change of the masters (optimizer step, polyak) keeps them in step.
    Every layer runs in bf16: keeping the narrow ones (14 inputs, 1 output) in fp32 was measured
    slower (docs/performance.md, issue 31).
    """

    def __init__(self, stack, dtype=torch.bfloat16):
        self.stack, self.dtype = stack, dtype
        self.masters = list(stack.parameters())
        self.copies = [p.detach().to(dtype).requires_grad_(p.requires_grad)
                       for p in self.masters]
        self.pairs = list(zip(self.copies[0::2], self.copies[1::2]))

    def __call__(self, x, members=None, detach=False):
        return self.stack(x.to(self.dtype), members, weights=self.pairs, detach=detach).float()

    @torch.no_grad()
    def refresh(self):
        torch._foreach_copy_(self.copies, self.masters)

    def zero_grad(self):
        for c in self.copies:
            c.grad = None

    @torch.no_grad()
    def push_grads(self):
        for master, copy in zip(self.masters, self.copies):
            master.grad = None if copy.grad is None else copy.grad.float()
            copy.grad = None
