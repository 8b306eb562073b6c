"""tools/verify_figures.py (`make verify`): the comparison rules on small made-up tables."""
import importlib.util
import io
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("verify_figures", ROOT / "tools" / "verify_figures.py")
V = importlib.util.module_from_spec(_spec)
sys.modules["verify_figures"] = V          # dataclasses look their module up while the class is made
_spec.loader.exec_module(V)

TOL = V.Tolerance(1e-6, 0.0)


def test_numbers_within_rtol_last_digit_or_changed():
    assert V.compare_numbers("1.0", "1.0", TOL) == "identical"
    assert V.compare_numbers("1.0000001", "1.0000002", TOL) == "close"          # 1e-7 relative
    assert V.compare_numbers("3.28757e-09", "3.28756e-09", TOL) == "digit"     # one printed unit (1e-14)
    assert V.compare_numbers("3.28757e-09", "3.28755e-09", TOL) == "changed"   # two printed units
    assert V.compare_numbers("14.2", "14.3", TOL) == "digit"
    assert V.compare_numbers("14.2", "14.4", TOL) == "changed"
    assert V.compare_numbers("nan", "nan", TOL) == "identical"
    assert V.compare_numbers("nan", "1", TOL) == "changed"
    assert V.compare_numbers("1e-17", "-3e-17", V.Tolerance(1e-6, 1e-12)) == "close"   # atol
    assert V.compare_numbers("1e-17", "-3e-17", TOL) == "changed"


def test_text_compares_words_exactly_and_numbers_by_tolerance():
    assert V.compare_text("f = 3.24 Hz", "f = 3.24 Hz", TOL)[0] == "identical"
    assert V.compare_text("f = 3.24 Hz", "f = 3.25 Hz", TOL)[0] == "digit"
    assert V.compare_text("match", "mismatch", TOL)[0] == "changed"
    assert V.compare_text("Table C.3 f21", "Table C.3 f21", TOL)[0] == "identical"
    assert V.compare_text("2 of 3", "2 of 3 rows", TOL)[0] == "changed"


def test_csv_names_row_and_column_of_a_change():
    rules = V.Rules(TOL, [{"file": "t.csv", "columns": ["noisy"], "rtol": 1e-2, "reason": "test"}])
    old = "name,value,noisy\na,1.000,5.0\nb,2.000,7.00\n"
    new = "name,value,noisy\na,1.003,5.01\nb,2.000,7.05\n"
    res = V.compare_csv("t.csv", old, new, rules)
    assert res.verdict == "changed"
    assert res.changes == ["row 1 (a), column 'value': 1.000 -> 1.003"]      # noisy column: within its override
    assert V.compare_csv("t.csv", old, old, rules).verdict == "identical"
    assert V.compare_csv("t.csv", old, old.replace("name", "label"), rules).verdict == "changed"
    assert "2 rows -> 1 rows" in V.compare_csv("t.csv", old, old.rsplit("b,", 1)[0], rules).changes


def test_png_is_reported_by_pixels():
    from PIL import Image

    def png(arr):
        buf = io.BytesIO()
        Image.fromarray(arr).save(buf, format="PNG")
        return buf.getvalue()

    a = np.zeros((10, 10, 3), np.uint8)
    b = a.copy()
    b[0, :5] = 255
    assert V.compare_png("f.png", png(a), png(a)).verdict == "identical"
    res = V.compare_png("f.png", png(a), png(b))
    assert res.verdict == "pixels" and "5.000 %" in res.note


def test_every_override_gives_a_reason(tmp_path):
    rules = V.load_rules()                      # the committed file parses and every override has a reason
    assert rules.default.rtol == 1e-6
    bad = tmp_path / "t.toml"
    bad.write_text('[[override]]\nfile = "figures/A/x.csv"\nrtol = 1e-3\n')
    with pytest.raises(SystemExit, match="reason"):
        V.load_rules(bad)
    bad.write_text('[[override]]\nfile = "figures/A/x.csv"\nrtol = 2\nreason = "r"\n')
    with pytest.raises(SystemExit, match="rtol"):
        V.load_rules(bad)
