"""Property: any valid dialect and channel set written reads back to the same SI values."""

from __future__ import annotations

import tempfile
from datetime import datetime
from pathlib import Path

import numpy as np
from hydraulic_sim_pkg.io.hydac import read_hydac
from hydraulic_sim_pkg.io.hydac_model import DATE_FORMATS, Dialect
from hydraulic_sim_pkg.io.hydac_writer import ChannelSpec, write_hydac
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hydraulic_sim_pkg import units

UNITS = ["bar", "psi", "mbar", "°C", "K", "l/min", "mm", "m", "N", "kN", "%", "V", "mA", "rpm"]


@st.composite
def dialects(draw: st.DrawFn) -> Dialect:
    sep = draw(st.sampled_from([";", ",", "\t"]))
    dec = "." if sep == "," else draw(st.sampled_from([".", ","]))
    thousands = draw(st.sampled_from([t for t in ("", ".", ",", " ", "'") if t not in (sep, dec)]))
    return Dialect(
        encoding=draw(st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "cp1252"])),
        separator=sep,
        decimal=dec,
        thousands=thousands,
        time_format=draw(st.sampled_from(["s", "ms", "clock", "datetime", "date+time"])),
        date_format=draw(st.sampled_from(DATE_FORMATS)),
        header_block=draw(st.booleans()),
        line_end=draw(st.sampled_from(["\n", "\r\n"])),
        quote=draw(st.booleans()),
    )


finite = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False, allow_infinity=False)


# derandomize: CI sees the same 50 examples every run (a failure is reproducible, never a
# flake); run with --hypothesis-seed=N locally to explore further
@settings(max_examples=50, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(
    dialect=dialects(),
    n=st.integers(min_value=1, max_value=40),
    units_=st.lists(st.sampled_from(UNITS), min_size=1, max_size=5),
    period_us=st.sampled_from([100, 250, 1000, 10000]),
    data=st.data(),
)
def test_random_dialects_read_back(
    dialect: Dialect, n: int, units_: list[str], period_us: int, data: st.DataObject
) -> None:
    t = np.arange(n) * (period_us * 1e-6)
    specs = []
    for k, unit in enumerate(units_):
        values = np.array(data.draw(st.lists(finite, min_size=n, max_size=n)), dtype=float)
        decimals = data.draw(st.sampled_from([None, 0, 3]))
        if decimals is not None:  # fixed digits: the SI values are what the text says
            values = np.round(values, decimals)
        specs.append(ChannelSpec(f"ch{k}", unit, units.to_si(values, unit), decimals=decimals))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.csv"
        start = datetime(2023, 11, 28, 9, 30, 1)
        write_hydac(path, t, specs, dialect=dialect, start_time=start)
        m = read_hydac(path)
    assert m.dialect.separator == dialect.separator
    # an all-ASCII cp1252 file is byte for byte a UTF-8 file: either reading is right
    same = {"cp1252", "utf-8"} if dialect.encoding == "cp1252" else {dialect.encoding}
    assert m.dialect.encoding in same
    assert m.dialect.time_format == dialect.time_format
    assert m.dialect.quote == dialect.quote
    assert m.n_samples == n and m.repairs == []
    np.testing.assert_allclose(m.time, t, rtol=0, atol=1e-9)
    for spec, ch in zip(specs, m.channels, strict=True):
        assert ch.unit == spec.unit
        np.testing.assert_allclose(ch.values, spec.values_si, rtol=1e-12, atol=1e-9)
