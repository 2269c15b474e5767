"""pa_osc.tools.campaign and ``pa-osc campaign``: the summary the robustness claims rest on."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pa_osc.cli import main
from pa_osc.tools.campaign import (
    RANGES,
    RUNAWAY_MARGIN,
    RUNAWAY_SPEED,
    CaseOutcome,
    draw_case,
    format_summary,
    make_robot,
    summary,
)


def outcome(seed: int, **changes: object) -> CaseOutcome:
    values: dict[str, object] = dict(
        seed=seed, n=4, final_error=1e-9, converged=True, max_p1_drift=1e-12,
        max_tau_osc=10.0, max_dq=1.0, min_sigma=0.3, error="", wall=1.0,
    )  # fmt: skip
    values.update(changes)
    return CaseOutcome(**values)  # type: ignore[arg-type]


def test_the_summary_counts_failures_and_takes_the_worst_of_the_finished_runs() -> None:
    outcomes = [
        outcome(0),
        outcome(1, converged=False, final_error=0.1, max_p1_drift=3e-10, max_tau_osc=5e3),
        outcome(2, converged=False, final_error=math.nan, max_tau_osc=1e9,
                error="QPError at t = 0.5 s: did not solve"),
    ]  # fmt: skip
    data = summary(outcomes)
    assert (data["cases"], data["converged"], data["exceptions"]) == (3, 1, 1)
    assert data["worst_p1_drift"] == 3e-10 and data["worst_tau_osc"] == 5e3
    text = format_summary(outcomes)
    assert "cases: 3" in text and "(33.3 %)" in text and "exceptions: 1" in text
    assert "3e-10 kg·m²/s (case 1)" in text and "QPError at t = 0.5 s" in text


def test_a_runaway_is_counted_by_the_stated_guarantee_and_every_miss_is_diagnosed() -> None:
    outcomes = [
        outcome(0, start_error=0.4, max_error=0.4),
        # ‖e‖ 4 cm above its start: within the margin; still converging
        outcome(1, converged=False, final_error=0.01, start_error=0.4, max_error=0.44),
        outcome(2, converged=False, final_error=4.45, start_error=2.1, max_error=5.6),
        outcome(3, converged=False, final_error=1e-3, start_error=0.4, max_error=0.4,
                max_dq=3.4e3),
        outcome(4, converged=False, final_error=0.05, start_error=0.2, max_error=0.2,
                stall="the run ended 0.05 m from the target at a constrained singularity"),
        outcome(5, converged=False, final_error=2e-6, start_error=0.3, max_error=0.3,
                saturated=0.25),
    ]  # fmt: skip
    assert [o.runaway for o in outcomes] == [False, False, True, True, False, False]
    assert outcomes[0].start_error + RUNAWAY_MARGIN < outcomes[2].max_error
    assert outcomes[3].max_dq > RUNAWAY_SPEED
    data = summary(outcomes)
    assert data["runaways"] == 2
    assert [o["diagnosis"] for o in data["outcomes"]] == [
        "",
        "still converging at the end",
        "ran away",
        "ran away",
        "stalled at a constrained singularity",
        "slowed by saturation (25.0 % of the steps)",
    ]
    text = format_summary(outcomes)
    assert "runaways: 2" in text and "case 4 (N = 4)" in text and "(start 0.2, max 0.2)" in text


def test_a_drawn_arm_has_its_links_in_the_ranges() -> None:
    case = draw_case(3)
    config = case.scenario.robot.config
    assert config is not None and 3 <= len(config.links) <= 7
    for link in config.links:
        assert RANGES["mass"][0] <= link.mass <= RANGES["mass"][1]
        assert RANGES["com"][0] <= link.com / link.length <= RANGES["com"][1]
        ratio = link.inertia / (link.mass * link.length**2)
        assert RANGES["inertia"][0] <= ratio <= RANGES["inertia"][1]
    drawn = [
        (
            link.mass,
            link.length,
            link.com / link.length,
            link.inertia / (link.mass * link.length**2),
        )
        for link in config.links
    ]
    same = make_robot(drawn)
    q = np.linspace(-1.0, 1.0, len(config.links))
    np.testing.assert_allclose(same.ee_position(q), case.scenario.robot.ee_position(q))


def test_the_command_prints_the_summary_and_writes_every_case(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "campaign.json"
    code = main(["campaign", "--cases", "1", "--seed", "14", "--json", str(path)])
    printed = capsys.readouterr().out
    data = json.loads(path.read_text())
    assert code == 0 and data["exceptions"] == 0
    assert data["cases"] == 1 and data["outcomes"][0]["seed"] == 14
    assert printed.startswith("cases: 1, converged to 1e-06 m: ")
    assert data["converged"] == int(data["outcomes"][0]["converged"])


def test_the_null_space_form_reaches_the_law_from_the_command(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """--null-space-form (default plain) is handed to the campaign, whose cases build the
    ID law with it; the CLI's choices are the law's."""
    import pa_osc.tools.campaign as campaign
    from pa_osc.cli.campaign import NULL_SPACE_FORMS as CLI_FORMS
    from pa_osc.core.laws import NULL_SPACE_FORMS

    assert CLI_FORMS == NULL_SPACE_FORMS
    forms: list[str] = []

    def fake(cases: int, *, seed: int, workers: int, null_space_form: str):
        forms.append(null_space_form)
        return iter(())

    monkeypatch.setattr(campaign, "iter_campaign", fake)
    assert main(["campaign", "--cases", "1"]) == 0
    assert main(["campaign", "--cases", "1", "--null-space-form", "dissipative"]) == 0
    assert forms == ["plain", "dissipative"]
    capsys.readouterr()
    for form in NULL_SPACE_FORMS:
        law = draw_case(3, null_space_form=form).scenario.make_law()
        assert law.null_space_form == form  # type: ignore[attr-defined]
    assert draw_case(3).scenario.null_space_form == "plain"
