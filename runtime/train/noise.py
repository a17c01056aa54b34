"""Coloured exploration noise: Gaussian sequences whose power spectrum falls as 1/f^β.

β = 0 is white noise (independent steps), β = 1 pink, β = 2 red (a random walk's
spectrum).  Pink noise mixes every time scale: slow components push a car up a hill or
pump a swing for tens of steps, fast ones still correct tick by tick — the default that
Eberhard et al. ("Pink Noise Is All You Need", ICLR 2023) found to serve more tasks than
white noise or any single correlation time.  Each sample is exactly N(0, 1) on its own, so
the policy's Gaussian log-probabilities are unchanged; only the steps of one sequence are
correlated.  A sequence is drawn by giving random complex Gaussian coefficients the
spectrum's amplitudes and transforming back (torch's generator, so a seed fixes it).
"""

from __future__ import annotations

import math

import numpy as np
import torch


def powerlaw_noise(beta: float, count: int, length: int, dims: int, dtype=None) -> torch.Tensor:
    """``count`` independent sequences [count, length, dims] of 1/f^β noise, each sample
    N(0, 1).  The zero frequency (each sequence's mean) takes the amplitude of the lowest
    one, 1/length."""
    f = torch.fft.rfftfreq(length, dtype=torch.float64)
    f[0] = 1.0 / length
    amp = f ** (-beta / 2.0)
    re = torch.randn(count, dims, f.numel(), dtype=torch.float64)
    im = torch.randn(count, dims, f.numel(), dtype=torch.float64)
    # the zero frequency (and Nyquist's, for an even length) is real: its variance goes to the real part
    real = [0, f.numel() - 1] if length % 2 == 0 else [0]
    im[..., real] = 0.0
    re[..., real] *= math.sqrt(2.0)
    x = torch.fft.irfft(torch.complex(re * amp, im * amp), n=length)
    weight = torch.full_like(amp, 4.0)
    weight[real] = 2.0
    std = torch.sqrt((weight * amp**2).sum()) / length  # each sample's std, exactly
    return (x / std).transpose(1, 2).to(dtype or torch.get_default_dtype())


def colored_step(
    buffer: torch.Tensor | None, position: np.ndarray, first: np.ndarray, beta: float, shape: tuple, length: int
) -> tuple[torch.Tensor, np.ndarray, torch.Tensor]:
    """One step of every env's noise [n, dims]: an env whose episode begins now (``first``)
    or whose sequence of ``length`` steps is used up draws a new sequence.  Returns the
    buffer [n, length, dims], each env's position in it and the step's noise."""
    n, dims = shape
    fresh = first | (position >= length)
    if buffer is None:
        buffer = powerlaw_noise(beta, n, length, dims)
        fresh = np.ones(n, dtype=bool)
    elif fresh.any():
        buffer = buffer.clone()
        buffer[torch.as_tensor(fresh)] = powerlaw_noise(beta, int(fresh.sum()), length, dims, buffer.dtype)
    position = np.where(fresh, 0, position)
    step = buffer[torch.arange(n), torch.as_tensor(position)]
    return buffer, position + 1, step
