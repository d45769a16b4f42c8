"""
Classic fixed-step fourth-order Runge-Kutta.

Fixed step on purpose: the plant must advance by exactly one physics step per
call so that an in-process run and a lockstep run over DDS are bit-identical.
"""

from __future__ import annotations

from typing import Callable, Sequence


def rk4_step(derivative: Callable[..., list[float]], state: Sequence[float], step: float,
             *inputs: object) -> list[float]:
    """Advance ``state`` by ``step`` with inputs held constant (zero-order hold)."""
    half = 0.5 * step
    k1 = derivative(state, *inputs)
    k2 = derivative([x + half * k for x, k in zip(state, k1)], *inputs)
    k3 = derivative([x + half * k for x, k in zip(state, k2)], *inputs)
    k4 = derivative([x + step * k for x, k in zip(state, k3)], *inputs)
    sixth = step / 6.0
    return [x + sixth * (a + 2.0 * (b + c) + e)
            for x, a, b, c, e in zip(state, k1, k2, k3, k4)]
