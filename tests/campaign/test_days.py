"""A season's products a day at a time (``campaign.validate.days``): every day-wise read
gives what the whole product read at once gives (the old path, on real files)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import windval
from windval.campaign.validate import days as days_module
from windval.campaign.validate.days import DayRecords, Product, cut_by_day
from windval.campaign.validate.rows import has_direction, time_between
from windval.io.netcdf import read_netcdf, to_netcdf
from windval.validation.averages import averaged_variables, block_average, speed_only
from windval.validation.averages import has_direction as vector_direction
from windval.validation.compare import at_height, compare, compare_averaged


@pytest.fixture(scope="module")
def products(samples, tmp_path_factory):
    """A real SoDAR (Remtech, a day of profiles) and sonic (Gill, a day) as run products."""
    folder = tmp_path_factory.mktemp("days")
    sodar = windval.open_dataset(samples / "remtech_sodar/niwe_20231207.dat", utc_offset=8)
    sonic = windval.open_dataset(samples / "gill_windsonic/ncas_cvao_sonic_2017-08-30.txt")
    return {
        "sodar": to_netcdf(sodar, folder / "sodar.nc"),
        "sonic": to_netcdf(sonic, folder / "sonic.nc"),
    }


def _splits(product: Product, n: int) -> list[np.datetime64]:
    """``n`` "days": split points spread over the records (any partition must do)."""
    t = product.times
    return [t[len(t) * k // n] for k in range(1, n)]


@settings(max_examples=6, deadline=None)
@given(data=st.data())
def test_some_records_read_are_the_whole_files_records(products, data):
    path = products["sodar"]
    whole = read_netcdf(path)
    n = whole.sizes["time"]
    a = data.draw(st.integers(0, n))
    b = data.draw(st.integers(a, n))
    xr.testing.assert_identical(read_netcdf(path, time=slice(a, b)), whole.isel(time=slice(a, b)))
    picks = np.array(sorted(data.draw(st.sets(st.integers(0, n - 1), max_size=20))), int)
    xr.testing.assert_identical(read_netcdf(path, time=picks), whole.isel(time=picks))


@pytest.mark.parametrize("budget", [1, 10**12])  # one read per day; every day in one read
def test_each_gives_every_selection_as_the_whole_product_does(products, monkeypatch, budget):
    monkeypatch.setattr(days_module, "READ_BYTES", budget)
    product = Product(products["sodar"])
    whole = read_netcdf(products["sodar"])
    n = whole.sizes["time"]
    selections = [np.arange(0, 5), np.arange(0, 0), np.arange(9, n // 2, 3), np.arange(n - 4, n)]
    got = list(product.each(selections))
    assert len(got) == len(selections)
    for sel, ds in zip(selections, got, strict=True):
        xr.testing.assert_identical(ds, whole.isel(time=sel))


@pytest.mark.parametrize("name, heights", [("sodar", [40.0, 100.0]), ("sonic", [None])])
def test_a_series_cut_day_by_day_is_the_whole_products_cut(products, monkeypatch, name, heights):
    monkeypatch.setattr(days_module, "READ_BYTES", 1)  # a read per day
    product = Product(products[name])
    whole = read_netcdf(products[name])
    keep = np.zeros(product.times.size, bool)
    keep[::3] = True  # records of the comparison's windows only
    for scalar in (False, True):
        cuts = cut_by_day(product, _splits(product, 3), heights, keep=keep, scalar=scalar)
        chosen = whole.isel(time=np.flatnonzero(keep))
        for h in heights:
            expected, note = at_height(speed_only(chosen) if scalar else chosen, h)
            xr.testing.assert_identical(cuts[h][0], expected)
            assert cuts[h][1] == note


def test_the_comparison_of_day_by_day_cuts_is_compare_of_the_whole_products(products):
    sodar = Product(products["sodar"])
    [(cut, note)] = cut_by_day(sodar, _splits(sodar, 4), [40.0]).values()
    ref = read_netcdf(products["sodar"])
    # the sonic at the SoDAR's 40-m gate, shifted onto its day: two series of real wind
    sonic_ds = read_netcdf(products["sonic"])
    shift = ref["time"].values[0] - sonic_ds["time"].values[0]
    sonic_ds = sonic_ds.assign_coords(time=sonic_ds["time"].values + shift)
    if "time_bounds" in sonic_ds:
        sonic_ds["time_bounds"] = sonic_ds["time_bounds"] + shift
    sonic_ds.attrs.pop("measurement_height_agl_m", None)
    old = compare(ref, sonic_ds, "600s", height=40.0, names=("sodar", "sonic"))
    new = compare_averaged(
        (block_average(cut, "600s"), note),
        (block_average(sonic_ds, "600s"), at_height(sonic_ds, 40.0)[1]),
        height=40.0,
        names=("sodar", "sonic"),
    )
    assert old.n == new.n and old.n > 0
    assert old.to_dict() == new.to_dict()
    xr.testing.assert_identical(old.blocks, new.blocks)


@pytest.mark.parametrize("name", ["sodar", "sonic"])
def test_the_averaged_variables_alone_average_as_the_whole_product(products, monkeypatch, name):
    # the series, hover and fused jobs read these alone: what they average is the same
    monkeypatch.setattr(days_module, "READ_BYTES", 1)
    whole = read_netcdf(products[name])
    product = Product(products[name], averaged_variables)
    assert set(product.variables) < set(whole.data_vars)  # something is left out
    bounds = [b for b in [whole["time"].attrs.get("bounds")] if b in whole]
    qc = [f"qc_{v}" for v in product.variables if f"qc_{v}" in whole]
    assert {*bounds, *qc} <= set(product.variables)
    assert product.record_bytes < Product(products[name]).record_bytes
    [got] = product.each([np.arange(whole.sizes["time"])])
    assert set(got.data_vars) == set(product.variables)
    names = list(product.variables)
    xr.testing.assert_identical(got[names], whole[names])
    a, b = block_average(got, "600s"), block_average(whole, "600s")
    a.attrs.pop("history"), b.attrs.pop("history")  # it names the call's time
    xr.testing.assert_identical(a, b)


def test_flags_are_the_whole_products_direction_decisions(products, monkeypatch):
    monkeypatch.setattr(days_module, "READ_BYTES", 1)
    for path in products.values():
        product, whole = Product(path), read_netcdf(path)
        for scalar in (False, True):
            expected = (
                has_direction(whole),
                vector_direction(speed_only(whole) if scalar else whole),
            )
            assert product.flags(_splits(product, 3), scalar=scalar) == expected
        none = np.zeros(product.times.size, bool)  # no record: no direction
        assert product.flags(_splits(product, 3), none) == (False, False)


def test_day_records_hold_each_flights_span_of_the_whole_product(products, monkeypatch):
    monkeypatch.setattr(days_module, "READ_BYTES", 1)
    product = Product(products["sodar"])
    whole = read_netcdf(products["sodar"])
    t = product.times

    class Flight:  # what DayRecords reads of a FlightPlan
        def __init__(self, day, a, b):
            self.day, self.start, self.end = day, t[a], t[b]

    flights = [Flight(1, 10, 20), Flight(1, 25, 30), Flight(2, 60, 70), Flight(3, 90, 95)]
    margin = np.timedelta64(20, "m")
    records = DayRecords(product, flights, margin)
    for f in [*flights, flights[0], flights[3]]:  # in order, then back to the first day
        got = time_between(records.of(f.day), f.start - margin, f.end + margin)
        xr.testing.assert_identical(got, time_between(whole, f.start - margin, f.end + margin))
