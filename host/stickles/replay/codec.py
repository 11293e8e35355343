"""Trajectories as small text: int16 millimetre steps, deflated, base64.

The format, decoded by viewer.js (and by the tests):

* each stickle's positions are quantised to its integer step of `step_mm`
  millimetres around its per-axis offset in millimetres (the centre of its
  range), so each value fits an int16. The step is 1 mm unless the stickle
  ranges over more than 65 m on some axis, when it grows to fit;
* the int16 values are laid out (n_stickles, 3, n_vertices, frames + 1), each
  time series replaced by its first value and then its frame-to-frame
  differences (wrapping modulo 2**16, as int16 arithmetic does);
* the bytes are split into planes, all low bytes then all high bytes, deflated
  (zlib stream) and base64 encoded.

Decoding: base64, inflate, join the planes (value = low | high << 8 as int16),
running sum over frames in int16, then `position_m = (q * step_mm[stickle] +
offset_mm[stickle, axis]) / 1000`.
"""

import base64
import zlib
from dataclasses import dataclass

import numpy as np

from ..errors import StickleError

_SPAN = 65000  # steps a stickle's range may use of int16's 65536 (rounding slack)
# zlib's level: 6 makes a 32-stickle, 900-frame rotating generation 1.3 % bigger
# than 9 does, in a fifteenth of the time (about 0.1 s against 1.5 s).
LEVEL = 6


@dataclass(frozen=True)
class Encoded:
    """One scene's positions as text.

    step_mm: (n_stickles,) int64 quantisation steps (mm); offsets_mm:
    (n_stickles, 3) int64; data: base64 of the deflated byte planes.
    """

    step_mm: np.ndarray
    offsets_mm: np.ndarray
    data: str


def encode_positions(vertices: np.ndarray) -> Encoded:
    """Encode (n_stickles, frames + 1, n_vertices, 3) positions in metres."""
    mm = np.asarray(vertices, dtype=np.float64) * 1000.0
    if not np.isfinite(mm).all():
        raise StickleError("replay positions contain NaN or infinity")
    lo = mm.min(axis=(1, 2))  # (n, 3)
    hi = mm.max(axis=(1, 2))
    step = np.maximum(1, np.ceil((hi - lo).max(axis=1) / _SPAN)).astype(np.int64)
    offsets = np.round((lo + hi) / 2.0).astype(np.int64)
    q = np.round((mm - offsets[:, None, None, :]) / step[:, None, None, None])
    series = q.astype(np.int16).transpose(0, 3, 2, 1)  # (n, 3, nv, frames + 1)
    deltas = np.diff(series, axis=-1, prepend=np.int16(0))
    planes = np.ascontiguousarray(deltas, dtype="<i2").view(np.uint8).reshape(-1, 2).T
    packed = zlib.compress(np.ascontiguousarray(planes).tobytes(), LEVEL)
    return Encoded(step, offsets, base64.b64encode(packed).decode("ascii"))
