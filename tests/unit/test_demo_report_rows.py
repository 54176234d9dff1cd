"""The demo's thesis-comparison rows when the run has no record of a thesis test."""

from __future__ import annotations

from towerwind.demo.report import thesis_comparison


def test_a_missing_thesis_test_is_one_row_without_none_keys():
    rows = thesis_comparison({})
    missing = [r for r in rows if r["towerwind_source"] == "no record of this kind in this run"]
    assert len(missing) == 2  # test 1 and test 2, one row each
    for r in rows:
        assert "None" not in str(r["summary_key"]) or r["summary_key"] is None
        assert "None" not in r["towerwind_source"]
