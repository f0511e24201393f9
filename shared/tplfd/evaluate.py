"""Accuracy of reproduced paths against the true paths of new scenes (issue 3's goals, Table 2).

A reproduced path runs on the model's canonical time; a true path on its own. Both are put on the
canonical time by their key events (:mod:`tplfd.learn.align`), then compared point by point:

    d_all, d_start, d_end     Table 2 (x, y, z), metres
    parts                     mean error over the instants the true tool is within ``work_height``
                              of the table (grasp, place, glue line), metres
    grasp_release             largest error at the true gripper switches, metres (nan: none)
"""

from __future__ import annotations

import numpy as np

from tplfd.learn.align import align_demonstrations
from tplfd.learn.metrics import d_all, d_end, d_start


def compare_to_truth(reproduced: np.ndarray, truth: np.ndarray, table_z: float = 0.0,
                     work_height: float = 0.07) -> dict[str, float]:
    """Errors of one reproduction.  reproduced : (T, 5), truth : (T', 5), columns t, x, y, z, g."""
    n = max(len(reproduced), len(truth))
    pair, _ = align_demonstrations([reproduced, truth], n, table_z, work_height)
    rep, true = pair[0], pair[1]
    err = np.linalg.norm(rep[:, 1:4] - true[:, 1:4], axis=1)
    at_parts = true[:, 3] - table_z < work_height
    switches = np.flatnonzero(np.diff(true[:, 4] > 0.5))
    return {
        "d_all": d_all(rep[:, 1:4], true[:, 1:4]),
        "d_start": d_start(rep[:, 1:4], true[:, 1:4]),
        "d_end": d_end(rep[:, 1:4], true[:, 1:4]),
        "parts": float(err[at_parts].mean()) if at_parts.any() else float("nan"),
        "grasp_release": float(err[switches].max()) if switches.size else float("nan"),
    }


def summarise(rows: list[dict[str, float]]) -> dict[str, float]:
    """Mean of every metric over scenes (nan-aware), and the worst 'parts' and 'grasp_release'."""
    keys = rows[0].keys()
    out = {k: float(np.nanmean([r[k] for r in rows])) for k in keys}
    out["parts_max"] = float(np.nanmax([r["parts"] for r in rows]))
    out["grasp_release_max"] = float(np.nanmax([r["grasp_release"] for r in rows]))
    return out
