"""The field's trackers packed for the compiled loop (csrc/linterp_trackers.{h,c}).

Each tracker's gains row, as the C step reads it: RAMSETE (b, ζ); LTV-LQR (Δv, n_v,
then its n_v × 6 gains table K(v_j), row-major 2 × 3 per entry); Stanley (k_e, k_s, k_h,
d); pure pursuit (its 8 Nav2 parameters, then its 3 switches as 0 or 1).
"""

from __future__ import annotations

import numpy as np

from ..core.ltvlqr import LTVLQR
from ..core.paths import RPP_DEFAULTS, RPP_SWITCHES, PurePursuit, Stanley
from ..core.trackers import Ramsete

__all__ = ["PATH_FOLLOWERS", "TRACKER_CODES", "tracker_gains"]

# controller codes of linterp_loop.h (LT_CTRL_RAMSETE, LT_CTRL_LTVLQR)
TRACKER_CODES = {Ramsete: 3, LTVLQR: 4, Stanley: 5, PurePursuit: 6}
# path followers read the whole reference: no one-sample step (CompiledController)
PATH_FOLLOWERS = (Stanley, PurePursuit)


def tracker_gains(ctrl) -> np.ndarray:
    """The (batch, ng) gains rows of a tracker."""
    if type(ctrl) is Ramsete:
        return np.ascontiguousarray(np.column_stack([ctrl.b, ctrl.zeta]), dtype=float)
    if type(ctrl) is PurePursuit:
        cols = [getattr(ctrl, nm) for nm in RPP_DEFAULTS]
        cols += [np.full(ctrl.batch, float(getattr(ctrl, nm))) for nm in RPP_SWITCHES]
        return np.ascontiguousarray(np.column_stack(cols), dtype=float)
    if type(ctrl) is Stanley:
        cols = [ctrl.k_e, ctrl.k_s, ctrl.k_h, ctrl.d]
        return np.ascontiguousarray(np.column_stack(cols), dtype=float)
    B, size = ctrl.batch, int(ctrl.size)
    head = np.column_stack([np.full(B, ctrl.v_max / (size - 1)), np.full(B, float(size))])
    return np.ascontiguousarray(np.concatenate([head, ctrl.table.reshape(B, -1)], axis=1))
