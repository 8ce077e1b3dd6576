"""The nested leave-one-law-out check (edge.verify.features.nested_lolo) on a synthetic feature dump.

Three synthetic 'laws' whose creep slope at each wet μ is a fixed multiple of law A's (no noise), so
every quantile, envelope point and look-up reading can be worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from edge.verify.features import MARGINS, meets_targets, nested_lolo, offline_lolo

K_DRY = 1.2e7  # N, every law's dry slope (the dry baseline the dump is normalised by)
A = {0.038: 0.10, 0.05: 0.14, 0.072: 0.20, 0.1: 0.25, 0.15: 0.30, 0.56: 1.0}  # slope / dry slope
SCALE = {"law_a": 1.0, "law_b": 2.0, "law_c": 1.5}  # wet slopes relative to law A's
HELD_MU = (0.56, 0.1, 0.072, 0.038)
N = 40  # rows per (law, role, μ)


def _dump(path, scale=SCALE):
    cols: dict[str, list] = {k: [] for k in ("mm", "quality", "mu_true", "law", "role", "run", "xi_rms",
                                             "f_own_q99", "t", "wheelset", "speed")}
    for law, k in scale.items():
        for role, mus in (("calibration", tuple(A)), ("heldout", HELD_MU)):
            for mu in mus:
                s = A[mu] if mu >= 0.4 else min(A[mu] * k, 0.7)
                mm = np.zeros((N, 7))
                mm[:, 2] = -s * K_DRY  # <F xi> with <xi xi> = 1: least-squares slope s K_DRY
                mm[:, 3] = 1.0
                mm[:, 0] = 1.2 * (s * K_DRY) ** 2
                mm[:, 5], mm[:, 6] = mm[:, 2], mm[:, 3]
                run = f"lolo-const-mu{mu}" if role == "heldout" else f"lolo-cal-mu{mu}"
                for key, val in (("mm", mm), ("quality", np.zeros(N, dtype=np.int64)),
                                 ("mu_true", np.full(N, mu)), ("law", np.full(N, law)),
                                 ("role", np.full(N, role)), ("run", np.full(N, run)),
                                 ("xi_rms", np.full(N, 3e-4)), ("f_own_q99", np.zeros(N)),
                                 ("t", np.arange(N) * 0.1), ("wheelset", np.zeros(N, dtype=np.int64)),
                                 ("speed", np.full(N, 50.0))):
                    cols[key].append(val)
    np.savez(path, **{k: np.concatenate(v) for k, v in cols.items()})
    return path


@pytest.fixture()
def dump(tmp_path):
    return _dump(tmp_path / "f.npz")


def test_inner_lolo_on_three_laws_cannot_choose_the_margin(dump):
    # the inner fits hold one law each: no spread, so the margin does nothing there, the inner targets
    # fail (one law's table read on another) and the rule falls back to the largest margin of the grid
    res = nested_lolo(dump, inner="lolo")
    assert set(res["folds"]) == set(SCALE)
    for fold in res["folds"].values():
        assert fold["inner_margin_inert"] and not fold["inner_met"]
        assert fold["chosen_margin"] == max(MARGINS)
    assert res["worst"] == offline_lolo(dump, law_margin=max(MARGINS))["left_out"]


def test_inner_on_known_laws_runs_picks_the_smallest_margin_meeting_the_targets(dump):
    res = nested_lolo(dump, inner="runs")
    for fold in res["folds"].values():
        m = fold["chosen_margin"]
        assert fold["inner_met"] and meets_targets(fold["inner"][m])
        assert not any(meets_targets(fold["inner"][x]) for x in fold["inner"] if x < m)
    # noise-free laws: their own held-out runs read exactly their calibration values, so margin 0 passes
    assert {f["chosen_margin"] for f in res["folds"].values()} == {0.0}
    # by hand, outer law B (slopes 2 x A) on the envelope of A and C (1.5 x A, margin 0): its μ 0.038
    # reading 0.20 lies between C's 0.038 point (0.15) and 0.05 point (0.21), log-log interpolated to
    # μ 0.048 > 1.2 x 0.038: never in region; with margin 1 (points 2.25 x A) it reads below the lowest
    # point, μ 0.038, always in region
    assert res["folds"]["law_b"]["outer"]["very_low"] == 0.0
    mu = np.exp(np.interp(np.log(0.20), np.log([0.15, 0.21]), np.log([0.038, 0.05])))
    assert mu > 1.2 * 0.038
    wide = nested_lolo(dump, inner="runs", margins=(1.0,))
    assert wide["folds"]["law_b"]["outer"]["very_low"] == 1.0


def test_nested_needs_enough_laws_and_a_known_inner_check(tmp_path):
    two = _dump(tmp_path / "two.npz", {"law_a": 1.0, "law_b": 2.0})
    with pytest.raises(ValueError, match="more laws"):
        nested_lolo(two, inner="lolo")
    with pytest.raises(ValueError, match="inner"):
        nested_lolo(two, inner="bogus")
