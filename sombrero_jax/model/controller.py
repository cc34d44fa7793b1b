"""The neurocontroller: an MLP mapping the spacecraft state to thrust angle and throttle."""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .genome import Layout, split_layers

U_SATURATION = 0.8  # the throttle saturates at 1 where u_raw >= 0.8 (MODEL.md section 3)


def output_law(o0: Array, o1: Array) -> tuple[Array, Array]:
    """The network's output law (MODEL.md section 3): (e, demand) of the raw outputs.

    The thrust angle is theta = -pi e (rad, e = exp(-o0^2) in (0, 1], theta = 0 prograde);
    the throttle is min(demand, 1) with demand = (1 - exp(-5 o1^2)) / 0.8.
    """
    return jnp.exp(-(o0**2)), (1.0 - jnp.exp(-5.0 * o1**2)) / U_SATURATION


class Controller(eqx.Module):
    """MLP: Linear(n_inputs -> H) + tanh, n_hidden x (Linear(H -> H) + tanh), Linear(H -> 2)
    (n_inputs = 4, the published inputs, or 6 with controller.inputs=phasing).

    Leaves may carry a leading population axis (stacked controllers).
    """

    weights: tuple[Float[Array, "out in"], ...]
    biases: tuple[Float[Array, " out"], ...]
    layout: Layout = eqx.field(static=True)

    def __init__(self, layout: Layout, *, key: jax.Array):
        """Random controller: weights and biases ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in))."""
        ws, bs = [], []
        for n_in, n_out in layout.layer_sizes:
            key, kw, kb = jax.random.split(key, 3)
            lim = 1.0 / math.sqrt(n_in)
            ws.append(jax.random.uniform(kw, (n_out, n_in), minval=-lim, maxval=lim))
            bs.append(jax.random.uniform(kb, (n_out,), minval=-lim, maxval=lim))
        self.weights, self.biases, self.layout = tuple(ws), tuple(bs), layout

    @classmethod
    def from_genome(cls, layout: Layout, genome: Float[Array, " L"]) -> Controller:
        """Unflatten the network part of a genome (MODEL.md section 3 layout)."""
        obj = object.__new__(cls)
        bs, ws = zip(*split_layers(layout, genome))
        object.__setattr__(obj, "weights", tuple(ws))
        object.__setattr__(obj, "biases", tuple(bs))
        object.__setattr__(obj, "layout", layout)
        return obj

    def raw(self, inputs: Float[Array, " 4"]) -> Float[Array, " 2"]:
        """The two raw network outputs (o0, o1)."""
        h = inputs
        n = len(self.weights)
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = w @ h + b
            if k < n - 1:
                h = jnp.tanh(h)
        return h

    def __call__(self, inputs: Float[Array, " 4"]) -> tuple[Float[Array, ""], Float[Array, ""]]:
        """Thrust angle theta (rad, in [-pi, 0), 0 = prograde) and throttle u in [0, 1]."""
        o = self.raw(inputs)
        e, demand = output_law(o[0], o[1])
        return -jnp.pi * e, jnp.minimum(demand, 1.0)


def flatten_controller(ctrl: Controller) -> Float[Array, " n"]:
    """The network part of a genome (without the three initial-condition genes)."""
    parts = []
    for w, b in zip(ctrl.weights, ctrl.biases):
        parts += [b, w.reshape(-1)]
    return jnp.concatenate(parts)
