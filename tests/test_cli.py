"""End-to-end command-line tests on real files: convert (one and several inputs), info."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import windval
from windval.api import check_one_instrument
from windval.cli import main
from windval.errors import ConfigError

GILL = "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt"
BIN_344 = "uas/ardupilot_bin/copter-3.4.4rc1_pixhawk1_althold_2016-12-23.bin"


def test_convert_concatenates_several_inputs_along_time(samples, tmp_path, capsys):
    lines = (samples / GILL).read_bytes().splitlines(keepends=True)
    first, second = tmp_path / "a.txt", tmp_path / "b.txt"
    # Overlapping halves: the 100 shared lines must appear once in the result.
    first.write_bytes(b"".join(lines[:2400]))
    second.write_bytes(b"".join(lines[2300:]))
    out = tmp_path / "both.nc"
    assert main(["convert", str(second), str(first), "-o", str(out)]) == 0
    capsys.readouterr()
    ds = windval.open_dataset(out)
    whole = windval.open_dataset(samples / GILL)
    np.testing.assert_array_equal(ds["time"].values, whole["time"].values)
    np.testing.assert_array_equal(ds["wind_speed"].values, whole["wind_speed"].values)
    assert ds.attrs["windval_records_read"] == whole.attrs["windval_records_read"] == 4413
    assert "repeated time stamps across files" in ds.attrs["windval_drop_reasons"]
    assert "a.txt" in ds.attrs["raw_files"] and "b.txt" in ds.attrs["raw_files"]


def test_convert_refuses_mixed_formats(samples, tmp_path, capsys):
    out = tmp_path / "x.nc"
    args = ["convert", str(samples / GILL), str(samples / BIN_344), "-o", str(out)]
    assert main(args) == 2
    assert "different formats" in capsys.readouterr().err
    assert not out.exists()


MCRAE = "asc_sodar/valcex_mcrae_20120101_first24records.sdr"
PRIMET = "asc_sodar/valcex_primet_test_reduced.sdr"
TLOGS = (
    "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-17.tlog",
    "uas/mavlink_tlog/copter-3.5.7_pixhawk_auto_2018-09-25.tlog",
)


@pytest.mark.parametrize(
    "logs",
    [(BIN_344, "uas/ardupilot_bin/copter-3.6.4_fmuv5_shorthovers_2019-03-27.bin"), TLOGS],
)
def test_convert_refuses_several_flight_logs_and_says_what_to_do(samples, tmp_path, capsys, logs):
    # Before: internal error AlignmentError on dimension 'segment' ({11, 21}).
    out = tmp_path / "cat.nc"
    assert main(["convert", *(str(samples / p) for p in logs), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("windval: error: 2 flight logs are 2 flights")
    assert "windval convert LOG -o LOG.nc" in err[0] and "windval estimate LOG..." in err[0]
    assert not out.exists()
    with pytest.raises(ConfigError, match="2 flights"):
        windval.open_datasets([samples / p for p in logs])


def test_open_datasets_refuses_several_uas_state_files(samples, tmp_path, capsys):
    one = tmp_path / "a.nc"
    assert main(["convert", str(samples / BIN_344), "-o", str(one)]) == 0
    other = tmp_path / "b.nc"
    other.write_bytes(one.read_bytes())
    with pytest.raises(ConfigError, match=r"\(flight states or estimates\) are 2 flights"):
        windval.open_datasets([one, other])


def test_convert_refuses_files_of_two_different_sodars(samples, tmp_path, capsys):
    # McRae and PRIMET (VALCEX): both ASC 4000i files of the same day, beams pointing
    # 80/170/0 and 0/90/0 deg. Before: internal error "coordinate 'beam_zenith' not present
    # in all datasets".
    out = tmp_path / "cat.nc"
    assert main(["convert", str(samples / PRIMET), str(samples / MCRAE), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not of one instrument" in err[0]
    assert "beam_azimuth 80/170/0 deg" in err[0] and "valcex_primet_test_reduced.sdr" in err[0]
    assert not out.exists()


def test_one_sodar_split_in_two_files_is_still_concatenated(samples, tmp_path):
    # The beam zenith of the phased array follows the speed of sound (15.51-15.52 deg
    # here): it is not a reason to refuse; the halves give back the whole file.
    data = (samples / MCRAE).read_bytes()
    starts = [
        i for i in range(len(data)) if data.startswith(b"SDR ", i) and (i == 0 or data[i - 1] == 10)
    ]
    assert len(starts) == 24
    first, second = tmp_path / "a.sdr", tmp_path / "b.sdr"
    first.write_bytes(data[: starts[12]])
    second.write_bytes(data[starts[12] :])
    ds = windval.open_datasets([second, first])
    whole = windval.open_dataset(samples / MCRAE)
    np.testing.assert_array_equal(ds["time"].values, whole["time"].values)
    np.testing.assert_array_equal(ds["wind_speed"].values, whole["wind_speed"].values)
    np.testing.assert_array_equal(ds["beam_zenith"].values, whole["beam_zenith"].values)


def test_datasets_of_different_stations_are_refused(samples):
    sonic = windval.open_dataset(samples / GILL)
    later = sonic.assign_coords(time=sonic["time"] + np.timedelta64(1, "D"))
    check_one_instrument([sonic, later])  # the same station on two days
    other = later.assign_coords(station="mast-2")
    with pytest.raises(ConfigError, match="station ids differ"):
        check_one_instrument([sonic, other])
    moved = later.assign_coords(latitude=16.85, longitude=-24.87)
    with pytest.raises(ConfigError, match="station latitude differs"):
        check_one_instrument([sonic.assign_coords(latitude=16.80, longitude=-24.87), moved])


def test_info_on_a_sodar_and_a_flight_log(samples, capsys):
    assert main(["info", str(samples / "asc_sodar/valcex_mcrae_20120101_first24records.sdr")]) == 0
    text = capsys.readouterr().out
    assert "format:      asc_sdr" in text
    assert "2012-01-01 08:00:00 .. " in text
    assert "15 .. 395 m (39 levels, step 10 m)" in text
    assert main(["info", str(samples / BIN_344)]) == 0
    text = capsys.readouterr().out
    assert "time fit:    753 fixes" in text and "segments:" in text and "takeoff" in text


def test_missing_utc_offset_is_one_line_exit_2(samples, capsys):
    assert main(["info", str(samples / "remtech_sodar/niwe_20231207.dat")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--utc-offset" in err[0]


def test_xarray_engine_entry_point(samples):
    from importlib.metadata import entry_points

    if not any(ep.name == "windval" for ep in entry_points(group="xarray.backends")):
        pytest.skip("windval is not installed, so its xarray entry point is not registered")
    ds = xr.open_dataset(samples / GILL, engine="windval")
    assert ds.attrs["windval_format"] == "gill_windsonic"
    assert ds.sizes["time"] == 4413


def _text_log(binary, path) -> None:
    """Write a text DataFlash log (.log) from a binary one, through pymavlink."""
    from pymavlink import DFReader

    reader = DFReader.DFReader_binary(str(binary))
    lines = ["FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns"]
    seen = set()
    while (m := reader.recv_msg()) is not None:
        name = m.get_type()
        if name in ("FMT", "FMTU", "UNIT", "MULT") or name.startswith("BAD"):
            continue
        fmt = reader.name_to_id.get(name)
        if name not in seen:
            f = reader.formats[fmt]
            lines.append(f"FMT, {fmt}, {f.len}, {name}, {f.format}, {','.join(f.columns)}")
            seen.add(name)
        values = [str(getattr(m, c)) for c in m.get_fieldnames()]
        lines.append(", ".join([name, *values]))
    path.write_text("\n".join(lines) + "\n")


def test_text_dataflash_log_gives_the_same_state(samples, tmp_path):
    text = tmp_path / "flight.log"
    _text_log(samples / BIN_344, text)
    assert windval.sniff_format(text) == "dataflash_text"
    ds_text = windval.open_dataset(text)
    ds_bin = windval.open_dataset(samples / BIN_344)
    assert ds_text.attrs["time_fit_fixes_used"] == ds_bin.attrs["time_fit_fixes_used"]
    assert ds_text.sizes["time"] == ds_bin.sizes["time"]
    np.testing.assert_allclose(ds_text["platform_roll"], ds_bin["platform_roll"], atol=0.011)
    np.testing.assert_allclose(ds_text["height"], ds_bin["height"], atol=0.01)


SDR = "asc_sodar/valcex_mcrae_20120101_first24records.sdr"


def test_bare_windval_prints_a_short_usage_on_stdout(capsys):
    assert main([]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("Usage: windval") and "convert" in out and "estimate" in out
    assert "Run 'windval --help'" in out and err == ""
    assert len(out.splitlines()) < 20  # short: not the whole help


def test_unknown_command_names_windval_help(capsys):
    assert main(["frobnicate", "x"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "windval: error: No such command 'frobnicate'. (see 'windval --help')"
    assert main(["info", "--bogus"]) == 2
    assert "(see 'windval info --help')" in capsys.readouterr().err


def test_help_lists_every_exit_status(capsys):
    from windval.cli import EXIT_SIGINT, EXIT_SIGPIPE, EXIT_SIGTERM

    assert main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for status in (0, 1, 2, EXIT_SIGINT, EXIT_SIGPIPE, EXIT_SIGTERM):
        assert f" {status} " in text, status
    assert (EXIT_SIGINT, EXIT_SIGPIPE, EXIT_SIGTERM) == (128 + 2, 128 + 13, 128 + 15)


def test_a_commands_exit_code_is_the_exit_status(monkeypatch):
    """click returns ``ctx.exit(code)``'s code under standalone_mode=False; main returns it."""
    import click

    from windval.cli import cli

    @click.command("exit-3")
    def exit_3() -> None:
        click.get_current_context().exit(3)

    monkeypatch.setitem(cli.commands, "exit-3", exit_3)
    assert main(["exit-3"]) == 3


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_anywhere_on_the_line_shows_the_traceback(samples, capsys, where):
    path = str(samples / "remtech_sodar/niwe_20231207.dat")  # needs --utc-offset: a DataError
    args = ["--debug", "info", path] if where == "before" else ["info", path, "--debug"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.rstrip().splitlines()[-1].startswith("windval: error: ")


def test_every_command_takes_quiet_verbose_and_debug_anywhere(capsys):
    from windval.cli import cli

    assert main(["--help"]) == 0
    listed = capsys.readouterr().out.split("Commands:")[1].split()
    names = sorted(cli.commands)
    assert "sysid" in names and set(names) <= set(listed)  # every command 'windval --help' lists
    for name in names:
        for flag in ("-q", "--quiet", "-v", "--verbose", "--debug"):
            assert main([flag, name, "--help"]) == 0, (flag, name)
            assert main([name, flag, "--help"]) == 0, (name, flag)
        shown = capsys.readouterr()
        assert "-q, --quiet" in shown.out and "-v, --verbose" in shown.out, name
        assert "--debug" in shown.out and shown.err == "", name


def test_info_json_matches_the_text(samples, capsys):
    import json

    assert main(["info", str(samples / SDR), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "asc_sdr" and d["time"]["start"].startswith("2012-01-01T08:00:00")
    assert d["heights"] == {"min_m": 15.0, "max_m": 395.0, "levels": 39, "step_m": 10.0}
    assert {v["name"] for v in d["variables"]} >= {"wind_speed", "wind_from_direction"}
    speed = next(v for v in d["variables"] if v["name"] == "wind_speed")
    assert speed["standard_name"] == "wind_speed" and speed["units"] == "m s-1"
    assert d["records"]["read"] == 24


def test_info_on_a_flight_log_says_aircraft_not_levels(samples, capsys):
    # Finding 11: heights "levels 1506 / step null" and "(1506 levels)" for a flight log.
    import json

    assert main(["info", str(samples / BIN_344), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    state = windval.open_dataset(samples / BIN_344)
    h = state["height"].values
    assert d["heights"] == {
        "min_m": float(np.nanmin(h)),
        "max_m": float(np.nanmax(h)),
        "aircraft": True,
    }
    assert main(["info", str(samples / BIN_344)]) == 0
    text = capsys.readouterr().out
    assert "m above ground (aircraft)" in text and "levels" not in text


def test_info_on_a_windval_netcdf_shows_its_format_and_content(samples, tmp_path, capsys):
    out = tmp_path / "sdr.nc"
    assert main(["convert", str(samples / SDR), "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "format:      netcdf (" in text and "content:     asc_sdr data" in text
    assert "format: ?" not in text and "15 .. 395 m (39 levels, step 10 m)" in text


def test_quiet_prints_nothing_and_verbose_prints_the_read_report(samples, tmp_path, capsys):
    out = tmp_path / "g.nc"
    assert main(["convert", str(samples / GILL), "-o", str(out), "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    assert main(["-v", "convert", str(samples / GILL), "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith(f"wrote {out}: gill_windsonic, 4413 records, 248 dropped")
    assert "read " in captured.err and "248 dropped: truncated or garbled line" in captured.err
    assert "UV polarity" in captured.err  # the reader's notes


def test_utc_offset_is_validated_for_every_format_and_accepts_iso(samples, tmp_path, capsys):
    out = tmp_path / "x.nc"
    for bad in ("abc", "100", "+05:75"):
        # The Gill host stamps carry their zone: the offset is not used, but still checked.
        assert main(["convert", str(samples / GILL), "-o", str(out), "--utc-offset", bad]) == 2
        assert "is not a UTC offset" in capsys.readouterr().err or not out.exists()
    assert not out.exists()
    remtech = str(samples / "remtech_sodar/niwe_20231207.dat")
    assert main(["convert", remtech, "-o", str(out), "--utc-offset", "+05:30"]) == 0
    iso = windval.open_dataset(out)
    hours = windval.open_dataset(remtech, utc_offset=5.5)
    np.testing.assert_array_equal(iso["time"].values, hours["time"].values)
    # 00:00 local (IST, UTC+05:30) is 18:30 UTC the day before.
    assert iso["time"].values[0] == np.datetime64("2023-12-06T18:30:00", "ns")


def test_utc_offset_that_does_not_apply_is_a_note_in_the_history(samples, tmp_path, capsys):
    out = tmp_path / "g.nc"
    assert main(["convert", str(samples / GILL), "-o", str(out), "--utc-offset", "-4"]) == 0
    assert "utc_offset not used: the host time stamps carry their zone" in capsys.readouterr().err
    ds = windval.open_dataset(out)
    assert "utc_offset not used: the host time stamps carry their zone" in ds.attrs["history"]
    assert "utc_offset not used" in ds.attrs["windval_options_not_applied"]


def test_no_compress_writes_without_zlib(samples, tmp_path, capsys):
    import netCDF4

    small, big = tmp_path / "z.nc", tmp_path / "raw.nc"
    assert main(["convert", str(samples / GILL), "-o", str(small)]) == 0
    assert main(["convert", str(samples / GILL), "-o", str(big), "--no-compress"]) == 0
    with netCDF4.Dataset(small) as z, netCDF4.Dataset(big) as raw:
        assert z["wind_speed"].filters()["zlib"] and not raw["wind_speed"].filters()["zlib"]
    assert big.stat().st_size > small.stat().st_size
    a, b = windval.open_dataset(small), windval.open_dataset(big)
    for ds in (a, b):  # written a second apart maybe: the time stamps of history differ
        del ds.attrs["history"]
    xr.testing.assert_identical(a, b)


def test_a_not_applied_offset_is_recorded_once_however_often_the_file_is_read(
    samples, tmp_path, capsys
):
    out = tmp_path / "g.nc"
    assert main(["convert", str(samples / GILL), "-o", str(out), "--utc-offset", "-4"]) == 0
    again = tmp_path / "again.nc"
    assert main(["convert", str(out), "-o", str(again)]) == 0
    ds = windval.open_dataset(again)
    assert ds.attrs["windval_options_not_applied"].count("utc_offset not used") == 1
    assert ds.attrs["history"].count("utc_offset not used") == 1


@pytest.mark.parametrize(
    ("option", "value"),
    [("--height", "nan"), ("--height", "-5"), ("--min-coverage", "nan"), ("--min-coverage", "2")],
)
def test_compare_refuses_heights_and_coverages_that_are_not_numbers(samples, capsys, option, value):
    # Finding 12: --height nan ran, printed "nan m" and silently used the 30 m gate.
    assert main(["compare", str(samples / MCRAE), str(samples / MCRAE), option, value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"windval: error: Invalid value for '{option}'")
    assert "is not a finite number" in err[0]


def test_compare_json_over_an_input_names_the_json_option(samples, tmp_path, capsys):
    # Finding 12: "choose another -o" for an option called --json.
    copy = tmp_path / "mcrae.sdr"
    copy.write_bytes((samples / MCRAE).read_bytes())
    assert main(["compare", str(copy), str(copy), "--json", str(copy)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith("choose another --json")
    assert copy.read_bytes() == (samples / MCRAE).read_bytes()
