"""The Paper A benchmark (flexlib.comparison): the chain LPM equals flexlib.lpm on one link; convergence order."""
import numpy as np
import pytest
import scipy.linalg as sl

from flexlib.studies import comparison as cmp


def test_lpm_chain_matches_lumped_beam_on_one_link():
    s = cmp.structures()["link3"]
    for n in (3, 7):
        M, K, b, lever = cmp.lpm_chain_matrices(s, n)
        f = np.sqrt(sl.eigh(K, M, eigvals_only=True)[:3]) / (2 * np.pi)
        ref = cmp.lpm_result(s, n)                      # flexlib.lpm.LumpedBeam
        np.testing.assert_allclose(f, ref["freq_hz"], rtol=1e-9)
        phi = np.linalg.solve(K, -9.81 * b)
        np.testing.assert_allclose(-lever @ phi, ref["static_m"], rtol=1e-9)


def test_methods_converge_to_the_tmm_reference():
    s = cmp.structures()["arm"]
    ref = cmp.reference(s)
    e_lpm = [abs(cmp.lpm_result(s, n)["freq_hz"][0] / ref["freq_hz"][0] - 1) for n in (4, 8)]
    assert 3.0 < e_lpm[0] / e_lpm[1] < 5.0                  # second order in 1/n_s
    fe = cmp.fem_result(s, 4)
    assert np.all(fe["freq_hz"] >= ref["freq_hz"] * (1 - 1e-9))
    assert abs(fe["static_m"] / ref["static_m"] - 1) < 1e-10  # Hermite elements are nodally exact in statics
    link3 = cmp.structures()["link3"]
    am, ref3 = cmp.amm_result(link3, 3), cmp.reference(link3)
    np.testing.assert_allclose(am["freq_hz"], ref3["freq_hz"], rtol=1e-9)   # exact modes of this very link
    assert abs(am["static_m"] / ref3["static_m"] - 1) < 1e-4


def test_winners_table():
    import pandas as pd
    conv = pd.DataFrame([
        {"structure": "x", "method": "TMM", "n": 0, "dof": 0, "max_err_f": 0.0, "err_static": 0.0},
        {"structure": "x", "method": "LPM", "n": 2, "dof": 2, "max_err_f": 0.5, "err_static": 0.0},
        {"structure": "x", "method": "LPM", "n": 9, "dof": 9, "max_err_f": 0.001, "err_static": 0.001},
        {"structure": "x", "method": "FEM", "n": 2, "dof": 4, "max_err_f": 0.001, "err_static": 0.0},
    ])
    w = cmp.winners(conv).set_index("method")
    assert w.loc["LPM", "dof_both"] == 9 and w.loc["FEM", "dof_both"] == 4 and w.loc["FEM", "best"] == "FEM"


def _fem_table(signed):
    """A convergence table with one structure: TMM reference 1, 10, 30 Hz and FEM rows with the given signed
    relative errors (one row per resolution n = 1, 2, ...)."""
    import pandas as pd

    ref = np.array([1.0, 10.0, 30.0])
    rows = [{"structure": "x", "method": "TMM", "n": 0, "dof": 0, **{f"f{j + 1}_hz": ref[j] for j in range(3)}}]
    for n, s in enumerate(signed, start=1):
        rows.append({"structure": "x", "method": "FEM", "n": n, "dof": 2 * n,
                     **{f"f{j + 1}_hz": ref[j] * (1 + s[j]) for j in range(3)}})
    return pd.DataFrame(rows)


def test_fem_from_above_is_a_test_that_can_fail():
    good = cmp.fem_from_above(_fem_table([(1e-2, 3e-2, 1e-1), (1e-3, 4e-3, 2e-2), (1e-4, 5e-4, 3e-3)]))
    assert good["above"] and good["decreasing"]
    below = cmp.fem_from_above(_fem_table([(1e-2, 3e-2, 1e-1), (-1e-3, 4e-3, 2e-2)]))   # under the reference
    assert not below["above"] and below["min_signed_err"] == pytest.approx(-1e-3)
    growing = cmp.fem_from_above(_fem_table([(1e-3, 3e-2, 1e-1), (1e-2, 4e-3, 2e-2)]))  # error grows with n
    assert growing["above"] and not growing["decreasing"]
    # the real comparison: consistent-mass Hermite elements converge from above on every structure
    conv = cmp.convergence(fast=True)
    real = cmp.fem_from_above(conv)
    assert real["above"] and real["decreasing"], real["signed"]
    ev = cmp.method_evidence(conv, cmp.winners(conv)).set_index(["method", "kind", "item"])
    assert ev.loc[("FEM", "disadvantage", "a"), "verdict"].startswith("agrees")


def test_time_tmm_vs_fem_reports_a_ratio_per_structure():
    conv = cmp.convergence(fast=True)
    t = cmp.time_tmm_vs_fem(cmp.winners(conv), repeat=1)
    assert set(t.structure) == set(cmp.structures()) and (t.ratio > 0).all()
    np.testing.assert_allclose(t.ratio, t.tmm_ms / t.fem_ms)
    with pytest.raises(ValueError, match="repeat"):
        cmp.time_tmm_vs_fem(cmp.winners(conv), repeat=0)
