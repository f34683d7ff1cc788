"""With-me-ness from Python on the generated demo session: whole session, an interval,
a sliding series, and the online estimator fed tick by tick.

Run: python examples/withmeness_api.py [OUT_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from withme.evaluation.study import analyze_session
from withme.data.config import load_preset
from withme.io.session import load_session
from withme.synthetic.session import make_session
from withme.withmeness.hard import (
    OnlineWithmeness,
    compute_withmeness,
    sliding_withmeness,
    trailing_withmeness,
)


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
    folder, _ = make_session(out)
    cfg = load_preset("hri2016")
    session = load_session(folder, cfg)
    result = analyze_session(session, cfg)
    print(f"session W, coding {result.withmeness_truth:.3f}, robot {result.withmeness_robot:.3f}")

    expected = session.expected(cfg)
    first_block = compute_withmeness(result.robot, expected, t0=10.0, t1=70.0)
    print(f"robot W over [10 s, 70 s): {first_block.w:.3f} ({first_block.d_w:.1f} s of "
          f"{first_block.d_e:.1f} s)")
    series = sliding_withmeness(result.robot, expected, window=30.0, step=1.0)
    print(f"sliding series: {len(series)} windows, min {np.nanmin(series.w):.2f}, "
          f"max {np.nanmax(series.w):.2f}")

    # Online: what a robot controller would see, one tick at a time.
    online = OnlineWithmeness(cfg.targets, cfg.phases, window=30.0, dt=cfg.tick)
    phase_names = session.phases.labels()
    current = None
    values = []
    for i, (t, code) in enumerate(zip(result.robot.times, result.robot.codes, strict=True)):
        phase = phase_names[i] or None
        if phase != current:
            online.set_phase(float(t), phase)
            current = phase
        values.append(online.update(float(t), int(code)).w)
    offline = trailing_withmeness(result.robot, expected, 300)
    same = np.allclose(values, offline, equal_nan=True, atol=1e-12)
    print(f"online W at the end: {values[-1]:.3f}; equals the offline trailing series: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
