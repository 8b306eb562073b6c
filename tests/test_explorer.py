"""flexlib.explorer: the arm drawing of Fig. C.5 and the explorer frame."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from flexlib.workbook import arm_explorer as explorer  # noqa: E402


def test_arm_figure_changes_with_the_configuration():
    fig_a, mds_a = explorer.arm_figure(45.0, -60.0, 2.0)
    fig_b, mds_b = explorer.arm_figure(90.0, 30.0, 2.0)
    ya = np.concatenate([ln.get_ydata() for ln in fig_a.axes[0].lines if len(ln.get_ydata())])
    yb = np.concatenate([ln.get_ydata() for ln in fig_b.axes[0].lines if len(ln.get_ydata())])
    assert len(mds_a) == 3
    assert ya.shape != yb.shape or not np.allclose(ya, yb)          # the drawing changes
    assert mds_a[2].freq_hz == pytest.approx(mds_b[2].freq_hz)       # link 3 never depends on q2, q3
    assert not np.allclose(mds_a[0].freq_hz, mds_b[0].freq_hz)       # link 1 does
    plt.close("all")


@pytest.mark.parametrize("kw, word", [(dict(q_deg=[0, 1]), "q_deg"), (dict(q_deg=[0, np.nan, 0]), "q_deg"),
                                      (dict(payload_kg=-1.0), "payload_kg"), (dict(amplitude=np.inf), "amplitude")])
def test_draw_arm_bad_input(kw, word):
    fig, ax = plt.subplots()
    args = dict(q_deg=[0.0, 0.0, 0.0])
    args.update(kw)
    with pytest.raises(ValueError, match=word):
        explorer.draw_arm(ax, **args)
    plt.close(fig)
