"""The thesis controller network (§5.3.2, Fig. 5.12): 2 inputs, 5 hidden tanh(kx), 1 output kx.

Inputs: the distance from the IR support to the step ahead ``d`` (m, the ``ir/distance``
range; out of range = the maximum range) and the chassis inclination ``beta`` (rad,
nose-up > 0, beta = gamma - theta, 5.5). Output: the front-part command theta (rad),
``k_out * sum`` clipped to ±π/2 in the thesis; here to [out_min, π/2] with out_min = 0
(deviation, see :class:`NetworkSpec`). 15 weights, no biases, as in the thesis.

Deviation (documented): the inputs are normalised before the first layer,
``x_d = (d - d_ref) / d_scale`` and ``x_beta = beta / beta_scale``. Centring the distance
gives the bias-free network a switching point inside the sensor range (the thesis's
raw-metre input leaves tanh(k w d) monotonic through d = 0, outside the range). The
weight count and layout are unchanged.

Weight layout: w[2j], w[2j+1] = weights of (x_d, x_beta) into hidden neuron j (j = 0..4);
w[10 + j] = weight of hidden neuron j into the output.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

N_HIDDEN = 5
N_WEIGHTS = 3 * N_HIDDEN  # 10 input->hidden + 5 hidden->output


@dataclass(frozen=True)
class NetworkSpec:
    """Fixed (not learnt) constants of the network."""

    k_hidden: float = 2.0
    k_out: float = 1.0
    d_ref: float = 0.80  # m: the maximum range ("nothing ahead") maps to 0
    d_scale: float = 0.40  # m
    beta_scale: float = 0.5  # rad
    out_limit: float = float(np.pi / 2)
    #: rad, the output's lower saturation (a deviation from the thesis, whose floor is -out_limit).
    #: 0 = the front part is never commanded below the chassis line: bent under it, it levers
    #: the chassis up about the rear pulley and moves the CoG back (a flip; so does the hand
    #: policy, max(., 0)). The bias-free network can then hold theta = 0 exactly
    #: over a whole region of inputs (any negative sum), which lowering the front part
    #: flat for the mass transfer over a 0.25 m nosing needs.
    out_min: float = 0.0
    #: rad, the beta input's floor (a deviation from the thesis, which has none). Nose-down
    #: pitch happens only past the last nosing (the top landing) or going down, which the
    #: training never shows the network; it is fed as level. Without it the shipped network
    #: answered the nose-down dip of pybullet's last step by raising the front part (+5 deg
    #: per degree of dip), which took away the nose's support: a forward tip-over.
    beta_min: float = 0.0
    #: rad added to the output before the saturation (a deviation from the thesis, whose output
    #: has none): the posture the network corrects. 0 for climbing; the descent network
    #: (:data:`DESCENT_NETWORK`) corrects the hand descent posture, which the bias-free network
    #: could not hold on a level landing (every input at 0 gives a zero sum).
    out_offset: float = 0.0

    def to_mapping(self) -> dict:
        return asdict(self)


def forward(weights: np.ndarray, distance: np.ndarray, beta: np.ndarray, spec: NetworkSpec = NetworkSpec()) -> np.ndarray:
    """theta command (rad) for a batch: weights (B, 15) or (15,), inputs (B,).

    Written with explicit element-wise sums so that a row gives bit-identical results
    whatever the batch it is evaluated in.
    """
    w = np.atleast_2d(np.asarray(weights, dtype=float))
    if w.shape[-1] != N_WEIGHTS:
        raise ValueError(f"need {N_WEIGHTS} weights per network, got {w.shape[-1]}")
    xd = (np.asarray(distance, dtype=float) - spec.d_ref) / spec.d_scale
    xb = np.maximum(np.asarray(beta, dtype=float), spec.beta_min) / spec.beta_scale
    out = np.zeros(np.broadcast_shapes(xd.shape, w.shape[:-1]))
    for j in range(N_HIDDEN):
        h = np.tanh(spec.k_hidden * (w[..., 2 * j] * xd + w[..., 2 * j + 1] * xb))
        out = out + w[..., 10 + j] * h
    return np.clip(spec.out_offset + spec.k_out * out, max(-spec.out_limit, spec.out_min), spec.out_limit)


class NetworkPolicy:
    """A population of networks as a simulator policy: row i of ``weights`` drives robot i."""

    takes_rows = True

    def __init__(self, weights: np.ndarray, spec: NetworkSpec = NetworkSpec()) -> None:
        self.weights = np.atleast_2d(np.asarray(weights, dtype=float))
        self.spec = spec

    def __call__(self, distance: np.ndarray, beta: np.ndarray, theta: np.ndarray,
                 rows: np.ndarray | None = None) -> np.ndarray:
        w = self.weights if rows is None else self.weights[rows]
        return forward(w, distance, beta, self.spec)


def hand_policy(distance: np.ndarray, beta: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The hand-written sanity policy (the scripted climb of b2p2_core.sim.scripts, as a policy).

    Raise the front to 40 deg when a step is within 0.70 m and the chassis is level;
    once the chassis pitches nose-up beyond 5 deg (the front hooked the nosing), bring
    the front part towards 30 deg above the horizontal and never below the chassis line
    (theta = max(30 deg - beta, 0)). Works in radians.
    """
    d = np.asarray(distance, dtype=float)
    b = np.asarray(beta, dtype=float)
    approach = np.where(d < 0.70, np.radians(40.0), 0.0)
    climbing = np.maximum(np.radians(30.0) - b, 0.0)
    return np.where(b >= np.radians(5.0), climbing, approach)


#: rad, the hand descent policy's posture: the front part this far below the chassis line
DESCENT_THETA = float(np.radians(-30.0))


#: The descent network's constants: the hand posture (``DESCENT_THETA``) plus a learnt correction
#: from the signed inclination (nose-down < 0 is what going down is about: no floor) and the
#: distance; the output may go down to -out_limit (the front part below the chassis line leads).
#: All-zero weights are the hand descent policy.
DESCENT_NETWORK = NetworkSpec(out_min=-float(np.pi / 2), beta_min=-float(np.inf), out_offset=DESCENT_THETA)


def descent_hand_policy(distance: np.ndarray, beta: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The hand-written descent policy (robot facing down the stair): the front part held
    30 deg below the chassis line from the top landing to the bottom, so that it reaches the
    next tread down before the CoG passes each nosing (the scripted descent of
    b2p2_core.sim.scripts, as a policy). Works in radians.
    """
    return np.full(np.broadcast_shapes(np.shape(distance), np.shape(beta), np.shape(theta)), DESCENT_THETA)
