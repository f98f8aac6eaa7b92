"""Where the pieces and the grippers go at the alignment (paper eq. 2): the assembled object at M, the
pieces `gap` apart along the disassembly direction, each gripper where it puts its held piece there."""
from __future__ import annotations

import numpy as np

from skills.geometry import inverse, translated


def piece_targets(M: np.ndarray, direction: np.ndarray, gap: float, arms: tuple[str, str]) -> dict[str, np.ndarray]:
    """World poses of the pieces' model frames at the alignment: piece 1 at -gap, piece 2 at +gap along d."""
    return {arms[0]: translated(M, -gap * direction), arms[1]: translated(M, gap * direction)}


def gripper_targets(pieces: dict[str, np.ndarray], in_hand: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Paper eq. 2: the gripper pose that puts the held piece (X_G_P) at its target pose."""
    return {arm: X_WP @ inverse(in_hand[arm]) for arm, X_WP in pieces.items()}
