"""``windval simulate``: a short window of the Kentland day from the command line."""

from __future__ import annotations

from pathlib import Path

import windval
from windval.cli import main

CAMPAIGN = str(Path(__file__).resolve().parents[1] / "campaigns" / "kentland-2018.yaml")


def test_simulate_a_window_of_the_day(tmp_path, capsys):
    args = ["simulate", CAMPAIGN, "--out", str(tmp_path), "--seed", "2"]
    assert main([*args, "--window", "13:00-13:20", "--only", "sonic,sr-sodar"]) == 0
    out = capsys.readouterr()
    assert "wrote 2 raw files and 2 truth files" in out.out
    ds = windval.open_dataset(tmp_path / "sr-sodar" / "20180605.dat", utc_offset=-4)
    assert ds.sizes["time"] == 4  # 13:05 .. 13:20 EDT, 300 s records
    assert (tmp_path / "truth" / "sonic.nc").is_file()


def test_simulate_errors_are_one_line_with_exit_2(tmp_path, capsys):
    assert main(["simulate", CAMPAIGN, "--out", str(tmp_path), "--only", "nothing"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1 and "--only: unknown 'nothing'" in err[0] and "kentland-2018.yaml" in err[0]
    )
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        Path(CAMPAIGN).read_text().replace("time_zone: America/New_York", "time_zone: Nowhere")
    )
    assert main(["simulate", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"windval: error: {bad}:") and "site.time_zone" in err
    assert main(["simulate", CAMPAIGN, "--out", str(tmp_path), "--window", "13:00"]) == 2


def test_simulate_seed_must_be_a_whole_number_from_zero(tmp_path, capsys):
    # Finding 8: --seed -1 was an internal error ValueError (rc 1).
    assert main(["simulate", CAMPAIGN, "--out", str(tmp_path), "--seed", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("windval: error: Invalid value for '--seed'")


def test_simulate_a_window_outside_the_day_is_an_error(tmp_path, capsys):
    # Finding 12: "wrote 0 raw files and 0 truth files", rc 0, no note.
    args = ["simulate", CAMPAIGN, "--out", str(tmp_path / "o"), "--window", "03:00-04:00"]
    assert main([*args, "--only", "sonic"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nothing to simulate in --window 03:00-04:00" in err[0]


def test_piped_simulate_prints_one_line_per_finished_task(tmp_path, capsys, monkeypatch):
    import windval.campaign.twin

    def fake_simulate(*args, progress=None, **kwargs):
        progress("started", 0, 2)  # as the twin does once its scenario is checked
        progress("sonic", 1, 2)
        progress("flight hover-1805", 2, 2)
        return type("R", (), {"raw": ["a"], "truth": ["b"]})()

    monkeypatch.setattr(windval.campaign.twin, "simulate_campaign", fake_simulate)
    # capsys's stderr is no terminal: --progress auto gives lines
    assert main(["simulate", CAMPAIGN, "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == "simulating kentland-2018: started (a line as each task finishes)"
    assert lines[1].startswith("simulating kentland-2018: [1/2] sonic, ")
    assert lines[2].startswith("simulating kentland-2018: [2/2] flight hover-1805, ")
    assert all(line.endswith(" s elapsed") for line in lines[1:])
    assert main(["simulate", CAMPAIGN, "--out", str(tmp_path), "--progress", "none"]) == 0
    assert capsys.readouterr().err == ""


class _Run:
    def __init__(self, tmp_path):
        self.plan = type("P", (), {"twin": True})()
        self.out, self.made, self.skipped = tmp_path, ["a", "b"], []
        self.report, self.summary = tmp_path / "report.html", tmp_path / "summary.json"


def test_campaign_progress_modes(tmp_path, capsys, monkeypatch):
    import windval.campaign

    def fake_run(*args, progress=None, **kwargs):
        progress("started", 0, 0)  # as the runner does once its inputs are checked
        progress("read sonic (made in 1.5 s)", 1, 2)
        progress("estimate hover-1805 published (up to date)", 2, 2)
        return _Run(tmp_path)

    monkeypatch.setattr(windval.campaign, "run", fake_run)
    assert main(["campaign", CAMPAIGN, "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "campaign: started (a line as each task finishes)"
    assert err[1].startswith("campaign: [1/2] read sonic (made in 1.5 s), ")
    assert err[2].startswith("campaign: [2/2] estimate hover-1805 published (up to date), ")
    assert main(["campaign", CAMPAIGN, "--out", str(tmp_path), "--progress", "bar"]) == 0
    err = capsys.readouterr().err
    assert "2/2" in err and "\x1b[" in err  # rich's bar, asked for on a pipe
    assert main(["-q", "campaign", CAMPAIGN, "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().err == ""
    assert main(["campaign", CAMPAIGN, "--out", str(tmp_path), "--progress", "none"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["campaign", CAMPAIGN, "--progress", "fancy"]) == 2
    assert "'fancy' is not one of" in capsys.readouterr().err
