"""The heat-map net's forward pass for one window in numpy, from the torch weights (the live path).

The intent_estimator scores one window per AoI sample (100 Hz). torch's per-call
overhead (module dispatch, the LSTM's and each transposed convolution's set-up)
is most of the cost of a window this small, so the live estimator runs the same
arithmetic here, in float32 like torch:

- the LSTM over the window's HISTORY rows, started from zero state each time as
  the net is (the window slides by one row per sample, so carrying the state on
  from the previous sample would not give the net's output: it would remember
  rows the window has dropped). The input projection of all rows is one matrix
  product; per step one (hidden x 4 hidden) product and the gates. The sigmoid
  gates use sigmoid(x) = (1 + tanh(x / 2)) / 2 with the halving folded into
  their weight rows (an exact power-of-two scaling), so one tanh serves all four
  gates.
- dense -> first transposed convolution: both linear with nothing between them,
  so they are one (hidden x C/2 * 14 * 14) matrix, composed once in float64;
  then the ReLU; then the second transposed convolution as its
  (C/2 * 14 * 14 x 28 * 28) matrix, stored sparse. The matrices are made by passing unit
  vectors through torch's own layers, so they are those layers exactly.

`NumpyHeatmap.from_model(model)` takes a snapshot of the model's weights: a
model trained further afterwards needs a new snapshot. tests/test_learned_heatmap.py
checks the output against torch's to 1e-5.
"""
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix

if TYPE_CHECKING:
    from .heatmap import HeatmapModel


def _layer_matrix(layer, in_shape):
    """The matrix (prod(in_shape), n_out) of a linear torch layer without its bias, float64."""
    import torch

    n = int(np.prod(in_shape))
    with torch.no_grad():
        eye = torch.eye(n, dtype=torch.float64).reshape((n,) + tuple(in_shape))
        out = torch.nn.functional.conv_transpose2d(
            eye, layer.weight.double(), None, stride=layer.stride, padding=layer.padding)
    return out.reshape(n, -1).numpy()


class NumpyHeatmap:
    """One (T, len(FEATURES)) window -> its flat (GRID * GRID,) heat map, as HeatmapModel.net."""

    def __init__(self, columns: ArrayLike, w_ih: np.ndarray, w_hh: np.ndarray, b: ArrayLike,
                 a1: ArrayLike, c1: ArrayLike, m2: ArrayLike, c2: float):
        self.columns = np.asarray(columns, dtype=np.intp)
        self.hidden = w_hh.shape[1]
        self.w_ih_t = np.ascontiguousarray(w_ih.T, dtype=np.float32)    # (n_in, 4H), gates scaled
        self.w_hh_t = np.ascontiguousarray(w_hh.T, dtype=np.float32)    # (H, 4H)
        self.b = np.asarray(b, dtype=np.float32)
        self.a1 = np.ascontiguousarray(a1, dtype=np.float32)            # (H, C/2 * 196)
        self.c1 = np.asarray(c1, dtype=np.float32)
        # the second convolution's matrix is 98 % zeros (each output cell sees 2 x 2 input cells
        # of each channel): as a sparse matrix its product costs a fiftieth of the dense one's
        self.m2_t = csr_matrix(np.asarray(m2, dtype=np.float32).T)     # (784, C/2 * 196)
        self.c2 = np.float32(c2)

    @classmethod
    def from_model(cls, model: "HeatmapModel") -> "NumpyHeatmap":
        """A snapshot of `model.net`'s weights (HeatmapModel)."""
        net = model.net
        h = model.hidden
        sd = {k: v.detach().double().numpy() for k, v in net.state_dict().items()}
        # gate rows i, f, g, o (torch's order); the sigmoid gates' pre-activations are halved
        scale = np.ones(4 * h)
        scale[:2 * h] = 0.5
        scale[3 * h:] = 0.5
        w_ih = sd["lstm.weight_ih_l0"] * scale[:, None]
        w_hh = sd["lstm.weight_hh_l0"] * scale[:, None]
        b = (sd["lstm.bias_ih_l0"] + sd["lstm.bias_hh_l0"]) * scale
        c = model.channels
        m1 = _layer_matrix(net.up1, (c, 7, 7))                          # (C * 49, C/2 * 196)
        a1 = sd["dense.weight"].T @ m1
        c1 = sd["dense.bias"] @ m1 + np.repeat(sd["up1.bias"], 14 * 14)
        m2 = _layer_matrix(net.up2, (c // 2, 14, 14))
        return cls(model.columns, w_ih, w_hh, b, a1, c1, m2, float(sd["up2.bias"][0]))

    def logits(self, window: ArrayLike) -> np.ndarray:
        """(GRID * GRID,) logits of one window (T, len(FEATURES))."""
        x = np.asarray(window, dtype=np.float32)[:, self.columns]
        g_in = x @ self.w_ih_t + self.b
        hd = self.hidden
        h = np.zeros(hd, dtype=np.float32)
        c = np.zeros(hd, dtype=np.float32)
        z = np.empty(4 * hd, dtype=np.float32)
        sig = np.empty(4 * hd, dtype=np.float32)
        ig = np.empty(hd, dtype=np.float32)
        # in place: at 25 steps of 100 cells the cost is the calls, not the arithmetic
        for t in range(len(g_in)):
            np.dot(h, self.w_hh_t, out=z)
            z += g_in[t]
            np.tanh(z, out=z)
            np.multiply(z, 0.5, out=sig)             # the i, f, o gates (g's slice is unused)
            sig += 0.5
            c *= sig[hd:2 * hd]
            np.multiply(sig[:hd], z[2 * hd:3 * hd], out=ig)
            c += ig
            np.tanh(c, out=h)
            h *= sig[3 * hd:]
        u = h @ self.a1 + self.c1
        np.maximum(u, 0.0, out=u)
        return self.m2_t @ u + self.c2

    def __call__(self, window: ArrayLike) -> np.ndarray:
        """(GRID * GRID,) heat map (softmax of the logits), float32."""
        z = self.logits(window)
        e = np.exp(z - z.max())
        return e / e.sum()
