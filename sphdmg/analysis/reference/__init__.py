"""Converged reference gauge histories of the paper's flyer plate (see README.md here)."""

from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def reference_history(case: str = "no_spall") -> tuple[np.ndarray, np.ndarray]:
    """(time s, stress_xx Pa, tension positive) 0.15 mm into the PMMA; case 'no_spall' or 'spall_cutoff'."""
    data = np.loadtxt(HERE / f"flyer_plate_gauge_{case}.csv", delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]
