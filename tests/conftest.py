"""Shared test fixtures: where the real sample files live, compliance checking."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

#: ``../shared/samples`` beside the clone: real instrument files, never copied here.
SAMPLES = Path(__file__).resolve().parents[1].parent / "shared" / "samples"


@pytest.fixture(scope="session")
def samples() -> Path:
    """The real sample folder; skips the test when it is absent."""
    if not SAMPLES.is_dir():
        pytest.skip(f"real sample files not found at {SAMPLES} (../shared/samples)")
    return SAMPLES


def cf_high_priority_failures(path: Path, tmp_path: Path, suite: str = "cf:1.8") -> list[str]:
    """Run the IOOS compliance checker and return the high-priority failures."""
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    CheckSuite.load_all_available_checkers()
    report = tmp_path / "cf-report.json"
    ComplianceChecker.run_checker(
        str(path),
        [suite],
        verbose=0,
        criteria="normal",
        output_filename=str(report),
        output_format="json",
    )
    result = json.loads(report.read_text())[suite]
    failures = []
    for item in result.get("high_priorities", []):
        scored, possible = item.get("value", (0, 0))
        if scored >= possible:
            continue
        msgs = "; ".join(item.get("msgs", []))
        failures.append(f"{item.get('name')}: {msgs}")
    return failures
