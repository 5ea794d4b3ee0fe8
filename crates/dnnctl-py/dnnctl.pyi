"""The learned controller of dnnctl (Sarabakha & Kayacan, ICRA 2019): DNN0 frozen or learning
online from a fuzzy rule base, the same controller ``dnnctl evaluate`` flies, bit for bit.

Frames and units: world frame with z up for states; errors ``e = y* - y`` in the heading frame
(x forward, y left, z up), m and m/s; commands ``(pitch rad, roll rad, z)``, z the vehicle's
z command the model was trained on (a vertical velocity in m/s, or a thrust in N on a
thrust-commanded vehicle), each clamped to its axis's limit. One step per control period of
the model (its ``control_rate_hz``; 100 Hz for a file that states none).
"""

import os
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Vec3 = Union[Sequence[float], npt.NDArray[np.float64]]
_Path = Union[str, "os.PathLike[str]"]

class OnlineController:
    """DNN0, frozen or learning online, with its error history.

    Settings (every one optional, the options of ``dnnctl evaluate``): ``mode`` ("online" or
    "frozen"), ``alpha``, ``learning_rate``, ``leak``, ``weight_bound`` (a number, "inf" or
    None for no bound), ``rule`` ({"rule": "gradient", "steps": 1} or {"rule":
    "quasi_newton", "window": 10}), ``normalize``, ``scales`` ([E m, Ed m/s] or None for the
    model's), ``beyond_range`` ("linear", "clamp" or "extrapolate"), ``bounding``, ``bias``,
    ``learner`` ("paper" or "ff", ``--learner``) and with "ff" ``feedforward``
    ({"acceleration_rate", "velocity_rate", "preview_s", "leak", "weight_bound",
    "velocity_small_m", "drag_bound", "velocity_still_m_s"}, the
    ``--ff-*`` options; a field not given keeps its default). The online "ff" learner steps
    by ``step_ahead``/``step_errors_ahead`` only. Declaring the vehicle: ``control_rate_hz``
    (the rate ``step`` is called at) and ``z_command`` ("vertical_velocity" or "thrust"), each
    refused with ValueError when the model's differs. An unknown or
    out-of-range setting raises ValueError; a missing model file OSError; a malformed one or
    one of another format version ValueError.
    """

    def __init__(self, model: _Path, **settings: Any) -> None: ...
    @staticmethod
    def from_json(text: str, **settings: Any) -> "OnlineController":
        """A controller from a model file's JSON text."""
    def step(
        self,
        position_m: _Vec3,
        velocity_m_s: _Vec3,
        yaw_rad: float,
        ref_position_m: _Vec3,
        ref_velocity_m_s: _Vec3,
        ref_acceleration_m_s2: Optional[_Vec3] = None,
    ) -> Tuple[float, float, float]:
        """One step from the measured and reference states (world frame, z up); the errors
        are rotated into the measured heading. The reference acceleration is checked and
        ignored. A NaN or infinite input raises ValueError and changes nothing; so does the
        online "ff" learner (it needs ``step_ahead``)."""
    def step_ahead(
        self,
        position_m: _Vec3,
        velocity_m_s: _Vec3,
        yaw_rad: float,
        ref_position_m: _Vec3,
        ref_velocity_m_s: _Vec3,
        ahead_velocity_m_s: _Vec3,
        ahead_acceleration_m_s2: _Vec3,
    ) -> Tuple[float, float, float]:
        """As ``step``, with the reference's velocity and acceleration at t + ``preview_s``
        (world frame): the step of the learner beyond the paper (``learner="ff"``); every
        learner takes it."""
    def step_errors_ahead(
        self,
        error_m: _Vec3,
        error_rate_m_s: _Vec3,
        ahead_velocity_m_s: _Vec3,
        ahead_acceleration_m_s2: _Vec3,
    ) -> Tuple[float, float, float]:
        """As ``step_errors``, with the reference ahead in the errors' heading frame."""
    def step_errors(
        self,
        error_m: _Vec3,
        error_rate_m_s: _Vec3,
        ref_acceleration_m_s2: Optional[_Vec3] = None,
    ) -> Tuple[float, float, float]:
        """One step from the heading-frame errors (m) and error rates (m/s)."""
    def replay(
        self,
        errors_m: npt.ArrayLike,
        error_rates_m_s: npt.ArrayLike,
        segments: Optional[Sequence[int]] = None,
    ) -> npt.NDArray[np.float64]:
        """Steps through arrays of shape (n, 3); returns the commands, shape (n, 3). The
        history restarts where ``segments`` changes (a log's dropouts, as shadow mode)."""
    def restart(self) -> None:
        """Forgets the error history, keeping what was learnt (after a dropout)."""
    def reset(self) -> None:
        """Back to DNN0's weights, no history, no events."""
    def save_weights(self, path: _Path) -> None:
        """Writes the current weights as a model file (atomically), loadable by this class,
        the C library and ``dnnctl evaluate --model``."""
    @property
    def events(self) -> Dict[str, int]:
        """The guards' counts since made or reset: nan_fallback, rollback, saturated."""
    @property
    def step_events(self) -> Dict[str, int]:
        """The guards' events of the last step (0 to 3 each)."""
    @property
    def command_limits(self) -> Tuple[float, float, float]:
        """Each axis's command limit (rad, rad, m/s)."""
    @property
    def preview_s(self) -> float:
        """How far ahead of each step the learner reads the reference, s (0 without
        feed-forward)."""
    @property
    def drift(self) -> float:
        """Largest distance of a weight from DNN0's."""
