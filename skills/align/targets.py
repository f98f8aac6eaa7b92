"""Where the pieces and the grippers go at the alignment (paper eq. 2): the assembled object at M, the
pieces `gap` apart along the disassembly direction, each gripper where it puts its held piece there."""
from __future__ import annotations

from collections.abc import Collection

import numpy as np

from skills.geometry import inverse, translated


def piece_targets(M: np.ndarray, direction: np.ndarray, gap: float, arms: tuple[str, str],
                  resting: Collection[str] = ()) -> dict[str, np.ndarray]:
    """World poses of the pieces' model frames at the alignment: piece 1 at -gap, piece 2 at +gap along d.
    Where the table holds one of them (`resting`: its arm), that one stays at M and the other is the whole
    2 gap away (the same gap between the seams)."""
    if any(arm in resting for arm in arms):
        return {arm: M if arm in resting else translated(M, (-2 * gap if k == 0 else 2 * gap) * direction)
                for k, arm in enumerate(arms)}
    return {arms[0]: translated(M, -gap * direction), arms[1]: translated(M, gap * direction)}


def direction_at(M_from: np.ndarray, direction: np.ndarray, M_to: np.ndarray) -> np.ndarray:
    """The disassembly direction (world) at alignment pose `M_from` as it is at `M_to`: the same direction in
    the object's frame, turned with it (M_to a piece's pose on the table: the direction turned with that piece)."""
    return M_to[:3, :3] @ (M_from[:3, :3].T @ direction)


def gripper_targets(pieces: dict[str, np.ndarray], in_hand: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Paper eq. 2: the gripper pose that puts the held piece (X_G_P) at its target pose, for each arm
    that holds one (`in_hand`)."""
    return {arm: X_WP @ inverse(in_hand[arm]) for arm, X_WP in pieces.items() if arm in in_hand}
