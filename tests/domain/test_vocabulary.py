"""The domain vocabulary's one function: which trial statuses the analysis takes."""

from __future__ import annotations

from pipeline.domain.vocabulary import analysed_statuses


def test_suspect_trials_are_analysed_only_when_asked() -> None:
    assert analysed_statuses(False) == ("ok",)
    assert analysed_statuses(True) == ("ok", "suspect")
    assert "skipped" not in analysed_statuses(True)
