"""Hostile campaign files (issue 15): ``windval campaign`` refuses them with one line and
exit 2, writes nothing outside its output folder, reads nothing outside its data folder."""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

import pytest
import yaml

import windval.campaign
from windval.campaign.plan import make_plan
from windval.campaign.schema import load_campaign
from windval.campaign.tasks import Layout
from windval.cli import main
from windval.errors import ConfigError

from .conftest import reduced_kentland


def _files(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*")}


def _rename_sonic(d, new):
    d["instruments"] = {new if k == "sonic" else k: v for k, v in d["instruments"].items()}
    for comp in d["comparisons"]:
        if comp.get("reference") == "sonic":
            comp["reference"] = new


def _alias_bomb(text: str) -> str:
    """The reviewer's bomb: 9 levels of 9 aliases inside the first flight's reader options."""
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("flights:")) + 1
    assert lines[at].startswith("- name: ")  # block style, as reduced_kentland writes it
    bomb = ["  reader:", '    a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    bomb += [f"    a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    return "\n".join([*lines[: at + 1], *bomb, *lines[at + 1 :]]) + "\n"


def _text_edit(fn):
    return ("text", fn)


def _insert_after(needle: str, new: str):
    def edit(text: str) -> str:
        lines = text.splitlines()
        at = next(i for i, line in enumerate(lines) if line.startswith(needle)) + 1
        return "\n".join([*lines[:at], new, *lines[at:]]) + "\n"

    return edit


ESCAPE = "../../../../x/escaped"

CASES = {
    # names that become paths
    "instrument-dotdot": (lambda d: _rename_sonic(d, ESCAPE), r"instrument name '\.\./"),
    "instrument-abs": (lambda d: _rename_sonic(d, "/abs"), r"instrument name '/abs'"),
    "instrument-slash": (lambda d: _rename_sonic(d, "a/b"), r"instrument name 'a/b'"),
    "flight-dotdot": (lambda d: d["flights"][0].update(name="../x"), r"flights\.0\.name"),
    "comparison-slash": (
        lambda d: d["comparisons"][0].update(name="a/b"),
        r"comparisons\.0\.name",
    ),
    "campaign-dotdot": (lambda d: d.update(name="../../../escape_name"), r"campaign name"),
    # data paths
    "log-abs": (lambda d: d["flights"][0].update(log="/etc/x.bin"), r"flights\.0\.log: .*absolute"),
    "log-dotdot": (lambda d: d["flights"][0].update(log="../x.bin"), r"flights\.0\.log: .*'\.\.'"),
    "files-dotdot": (
        lambda d: d["instruments"]["sonic"].update(files="../../*.txt"),
        r"instruments\.sonic\.files: .*'\.\.'",
    ),
    # resource bombs
    "period-1ns": (
        lambda d: d["comparisons"][0].update(period="0.000000001s"),
        r"comparisons\.0\.period: .*from 1 s to 24 h",
    ),
    "alias-bomb": (_text_edit(_alias_bomb), r"aliases expand to more than"),
    "title-20MiB": (
        _text_edit(lambda t: t.replace("title: ", "title: " + "x" * (20 << 20), 1)),
        r"reads at most 1048576",
    ),
    "deep-nesting": (
        _text_edit(_insert_after("title:", "description: " + "[" * 5000 + "]" * 5000)),
        r"nest",
    ),
    "long-number": (
        _text_edit(_insert_after("title:", "description: " + "9" * 5000)),
        r"a number of 5000 characters",
    ),
    "duplicate-key": (
        _text_edit(_insert_after("data:", "data: somewhere-else")),
        r"duplicate key 'data' \(lines \d+ and \d+\)",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_cli_refuses_hostile_campaigns_with_one_line(tmp_path, monkeypatch, capsys, case):
    edit, message = CASES[case]
    work = tmp_path / "a" / "b" / "work"
    work.mkdir(parents=True)
    path = reduced_kentland(work)
    if isinstance(edit, tuple):
        path.write_text(edit[1](path.read_text()))
    else:
        data = yaml.safe_load(path.read_text())
        edit(data)
        path.write_text(yaml.safe_dump(data, sort_keys=False, width=1 << 30))
    monkeypatch.chdir(work)
    before = _files(tmp_path)
    out = work / "out"
    # the campaign's name case runs without --out (its default ./<name>)
    args = [] if case.startswith("campaign") else ["--out", str(out)]
    start = time.perf_counter()
    status = main(["campaign", str(path), *args])
    seconds = time.perf_counter() - start
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and err[0].startswith("windval: error: "), err
    assert re.search(message, err[0]), err[0]
    assert "Traceback" not in err[0]
    new = _files(tmp_path) - before
    assert all(p == out or out in p.parents for p in new), new
    assert not (tmp_path / "x").exists() and not (tmp_path / "escape_name").exists()
    assert seconds < 10.0  # a second or so on an idle machine: nothing runs after the load


def test_cli_refuses_a_folder_as_campaign_file(tmp_path, capsys):
    status = main(["campaign", str(tmp_path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "a folder" in err[0]
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------- the second line of defence


def test_layout_keeps_every_output_inside_the_output_folder(tmp_path):
    layout = Layout(tmp_path / "out")
    assert layout.instrument("sonic") == tmp_path / "out" / "netcdf" / "sonic.nc"
    assert layout.estimate("hover-1805", "published").parent.name == "estimates"
    for bad in ("../../x", "/abs/x", "../../../escaped"):
        with pytest.raises(ConfigError, match="outside the output folder"):
            layout.instrument(bad)
        with pytest.raises(ConfigError, match="outside the output folder"):
            layout.interference(bad)
    for bad in ("/abs/x", "../../../escaped"):  # estimates are two levels down
        with pytest.raises(ConfigError, match="outside the output folder"):
            layout.estimate(bad, "published")
    with pytest.raises(ConfigError, match="outside the output folder"):
        layout.check(tmp_path / "elsewhere.nc")


def test_layout_refuses_a_link_out_of_the_output_folder(tmp_path):
    (tmp_path / "out" / "netcdf").mkdir(parents=True)
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "out" / "netcdf" / "estimates").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ConfigError, match="outside the output folder"):
        Layout(tmp_path / "out").estimate("hover-1805", "published")


def _unchecked(campaign, **instruments_or_fields):
    """The campaign with fields changed without validation (a campaign built in memory)."""
    return campaign.model_copy(update=instruments_or_fields)


def test_run_refuses_an_unsafe_name_of_a_campaign_built_in_memory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    c = load_campaign(reduced_kentland(tmp_path))
    insts = {("../../x/escaped" if k == "sonic" else k): v for k, v in c.instruments.items()}
    out = tmp_path / "a" / "out"
    with pytest.raises(ConfigError, match=r"instrument '\.\./\.\./x/escaped' would be written"):
        windval.campaign.run(_unchecked(c, instruments=insts), out)
    assert not (tmp_path / "a").exists()
    with pytest.raises(ConfigError, match="outside the output folder"):
        windval.campaign.run(_unchecked(c, name="../escape_name"))
    assert not (tmp_path.parent / "escape_name").exists()


def test_plan_reads_nothing_outside_the_data_folder(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    (tmp_path / "outside.bin").write_bytes(b"")  # exists, so only the rule can refuse it
    c = load_campaign(reduced_kentland(tmp_path))
    flights = [c.flights[0].model_copy(update={"log": "../outside.bin"})]
    with pytest.raises(ConfigError, match=r"log '\.\./outside\.bin' is outside the data folder"):
        make_plan(_unchecked(c, flights=flights), data)
    flights = [c.flights[0].model_copy(update={"log": os.fspath(tmp_path / "outside.bin")})]
    with pytest.raises(ConfigError, match="is outside the data folder"):
        make_plan(_unchecked(c, flights=flights), data)
