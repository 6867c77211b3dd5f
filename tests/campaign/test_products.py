"""When a campaign product is up to date: content, configuration, version and outputs."""

from __future__ import annotations

import hashlib
import json
import os

import pytest

from windval._version import __version__
from windval.campaign.products import Manifest, Record, config_hash, stamps, up_to_date
from windval.errors import DataError


@pytest.fixture
def product(tmp_path):
    raw = tmp_path / "raw.txt"
    raw.write_text("13:00 2.1 284\n")
    out = tmp_path / "out.nc"
    out.write_bytes(b"CDF")
    config = config_hash({"period": "300s"})
    record = Record("instrument/sonic", config, stamps([raw]), [str(out)])
    return raw, out, config, record


def test_stamps_hold_the_content_hash(product):
    raw, _, _, record = product
    (stamp,) = record.inputs.values()
    assert stamp["sha256"] == hashlib.sha256(raw.read_bytes()).hexdigest()
    assert stamp["size"] == raw.stat().st_size


def test_unchanged_inputs_are_up_to_date(product):
    raw, _, config, record = product
    assert up_to_date(record, config, stamps([raw], record))


def test_a_touched_file_with_the_same_content_is_up_to_date(product):
    raw, _, config, record = product
    st = raw.stat()
    os.utime(raw, ns=(st.st_atime_ns, st.st_mtime_ns + 5_000_000_000))
    now = stamps([raw], record)
    assert now[str(raw)]["mtime_ns"] != record.inputs[str(raw)]["mtime_ns"]
    assert up_to_date(record, config, now)


def test_changed_content_configuration_version_or_lost_output_is_not(product):
    raw, out, config, record = product
    assert not up_to_date(record, config_hash({"period": "600s"}), stamps([raw], record))
    assert not up_to_date(None, config, stamps([raw]))
    old = Record(**{**record.__dict__, "version": "0.0.0-other"})
    assert __version__ != "0.0.0-other"
    assert not up_to_date(old, config, stamps([raw], record))
    raw.write_text("13:00 2.2 284\n")
    assert not up_to_date(record, config, stamps([raw], record))
    raw.write_text("13:00 2.1 284\n")
    assert up_to_date(record, config, stamps([raw], record))
    out.unlink()
    assert not up_to_date(record, config, stamps([raw], record))


def test_another_set_of_inputs_is_not_up_to_date(product, tmp_path):
    raw, _, config, record = product
    other = tmp_path / "more.txt"
    other.write_text("x")
    assert not up_to_date(record, config, stamps([raw, other], record))


def test_manifest_round_trip_and_a_damaged_manifest(product, tmp_path):
    _, _, _, record = product
    m = Manifest(tmp_path)
    m.put(record)
    data = json.loads((tmp_path / "manifest.json").read_text())
    assert data["windval_version"] == __version__
    back = Manifest(tmp_path).get("instrument/sonic")
    assert back is not None and back.status == "up to date"
    assert back.inputs == record.inputs and back.outputs == record.outputs
    (tmp_path / "manifest.json").write_text("{not json")
    assert Manifest(tmp_path).records == {}


def test_a_missing_input_is_a_data_error(tmp_path):
    with pytest.raises(DataError, match="input file not found"):
        stamps([tmp_path / "absent.dat"])


def _tree(top, package):
    """A campaign folder with its data, a run folder, and a shipped descriptor."""
    (top / "data").mkdir(parents=True)
    (top / "data" / "log.csv").write_text("t,roll\n0,1\n")
    (package / "instruments").mkdir(parents=True)
    (package / "instruments" / "solo.yaml").write_text("kind: aircraft\n")
    (top / "out").mkdir()
    return top


def _run(top, package, manifest):
    """One product made from a data file and a shipped descriptor, through ``execute``."""
    from types import SimpleNamespace

    from windval.campaign.tasks import Job, Layout, execute

    made = []

    def fn(job):
        made.append(job.key)
        out = job.layout.root / "netcdf" / "x.nc"
        out.parent.mkdir(exist_ok=True)
        out.write_bytes(b"CDF")
        return [str(out)], {}

    campaign = SimpleNamespace(folder=top)
    job = Job(
        key="estimate/x/published",
        fn=fn,
        plan=SimpleNamespace(campaign=campaign),
        layout=Layout(top / "out"),
        inputs=(str(top / "data" / "log.csv"), str(package / "instruments" / "solo.yaml")),
        config="c",
    )
    record = execute(job, manifest.get(job.key))
    manifest.put(record)
    return record, made


def test_inputs_are_named_portably_and_a_moved_clone_or_another_install_is_up_to_date(
    tmp_path, monkeypatch
):
    from windval.campaign import products

    # the first run: an editable install, the package in the clone at a/
    top = _tree(tmp_path / "a" / "clone", tmp_path / "a" / "clone" / "windval")
    monkeypatch.setattr(products, "PACKAGE", top / "windval")
    record, made = _run(top, top / "windval", Manifest(top / "out"))
    assert made == ["estimate/x/published"]
    assert set(record.inputs) == {"campaign:data/log.csv", "package:instruments/solo.yaml"}
    # the clone moved to b/, and windval now a regular install elsewhere (same content)
    moved = tmp_path / "b" / "clone"
    moved.parent.mkdir()
    os.rename(top, moved)
    site = tmp_path / "site-packages" / "windval"
    (site / "instruments").mkdir(parents=True)
    (site / "instruments" / "solo.yaml").write_text("kind: aircraft\n")
    monkeypatch.setattr(products, "PACKAGE", site)
    record, made = _run(moved, site, Manifest(moved / "out"))
    assert made == [] and record.status == "up to date"
    # a shipped descriptor with other content is made again
    (site / "instruments" / "solo.yaml").write_text("kind: aircraft\nmass: 1\n")
    record, made = _run(moved, site, Manifest(moved / "out"))
    assert made == ["estimate/x/published"]


def test_an_input_named_by_a_moved_absolute_path_is_matched_by_its_content(product, tmp_path):
    raw, _, config, record = product
    elsewhere = tmp_path / "moved" / "raw.txt"
    elsewhere.parent.mkdir()
    elsewhere.write_bytes(raw.read_bytes())
    assert up_to_date(record, config, stamps([elsewhere]))
    elsewhere.write_text("13:00 9.9 284\n")
    assert not up_to_date(record, config, stamps([elsewhere]))
