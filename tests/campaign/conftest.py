"""A reduced Kentland day for the campaign runner's tests (and the notebook's)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

CAMPAIGNS = Path(__file__).resolve().parents[2] / "campaigns"
KENTLAND = CAMPAIGNS / "kentland-2018.yaml"
CROWE = CAMPAIGNS / "crowe-2020.yaml"

#: The reduced day: one hover, one profile, the ground instruments for about an hour, and
#: a tiny identification set (one flight at hover, one at the profile's 1.5 m/s).
FLIGHTS = ("hover-1805", "profile-1844")
PERIOD = {"start": "18:00", "end": "19:05"}


def reduced_kentland(folder: Path, *, models: list[str] | None = None) -> Path:
    """Write the reduced Kentland campaign into ``folder`` and return its path."""
    data = yaml.safe_load(KENTLAND.read_text())
    data["flights"] = [f for f in data["flights"] if f["name"] in FLIGHTS]
    data["period"] = dict(PERIOD)
    for manoeuvre in ("trim_sweep", "heading_check"):  # flown after a hover: one kept
        entry = data["twin"].get(manoeuvre) or {}
        if "after" in entry:
            entry["after"] = [n for n in entry["after"] if n in FLIGHTS]
    for inst in data["instruments"].values():
        inst.pop("period", None)
    data["identification"].update(ascent_rates=[0.0, 1.5], repeats=1)
    data["comparisons"][0]["window"] = dict(PERIOD)
    data["comparisons"][1]["window"] = dict(PERIOD)
    data["outputs"]["dpi"] = 30  # the smallest figures: the test suite's time
    if models is not None:
        data["estimation"]["models"] = models
    data["data"] = "no-real-data-here"
    path = folder / "kentland-reduced.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="session")
def kentland_run(tmp_path_factory):
    """The runner on the reduced day, on its twin: (campaign file, CampaignRun)."""
    import windval.campaign

    folder = tmp_path_factory.mktemp("campaign-run")
    path = reduced_kentland(folder)
    return path, windval.campaign.run(path, folder / "out")
