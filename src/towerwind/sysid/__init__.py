"""System identification of the tower: subspace methods (N4SID, PBSID-opt) and models.

Entry points: :func:`identify_n4sid`, :func:`identify_pbsid`, the Hammerstein tower
helpers :func:`identify_tower` / :func:`tower_signals` / :func:`bem_thrust_input`, the
one-mode output-error baseline :func:`fit_one_mode_oe`, and :class:`StateSpaceModel`.
"""

from __future__ import annotations

from towerwind.sysid.baseline import fit_one_mode_oe
from towerwind.sysid.identify import (
    IdentificationWarning,
    identify_n4sid,
    identify_pbsid,
    order_from_singular_values,
)
from towerwind.sysid.metrics import fit_percent, vaf
from towerwind.sysid.modal import modes_of
from towerwind.sysid.model import FORMAT_VERSION, ContinuousModel, StateSpaceModel
from towerwind.sysid.preprocess import (
    decimate_signals,
    remove_trend,
    resample_to,
    split_train_validation,
)
from towerwind.sysid.tower import (
    TILT_INPUT,
    bem_thrust_input,
    identify_tower,
    rotor_tilt_moment,
    tower_signals,
)

__all__ = [
    "FORMAT_VERSION",
    "ContinuousModel",
    "IdentificationWarning",
    "StateSpaceModel",
    "TILT_INPUT",
    "bem_thrust_input",
    "decimate_signals",
    "fit_one_mode_oe",
    "fit_percent",
    "identify_n4sid",
    "identify_pbsid",
    "identify_tower",
    "modes_of",
    "order_from_singular_values",
    "remove_trend",
    "resample_to",
    "rotor_tilt_moment",
    "split_train_validation",
    "tower_signals",
    "vaf",
]
