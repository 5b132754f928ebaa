"""Clock-time first columns (date in the header, midnight roll-over), quoted fields, and the
compiled writer against the Python one: round trips through real files."""

from __future__ import annotations

from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
from hydac_helpers import text_file
from hydraulic_sim_pkg.errors import LoggerFileError
from hydraulic_sim_pkg.io import hydac_textfmt
from hydraulic_sim_pkg.io.hydac import read_hydac
from hydraulic_sim_pkg.io.hydac_model import Dialect
from hydraulic_sim_pkg.io.hydac_writer import ChannelSpec, write_hydac

from hydraulic_sim_pkg import units

START = datetime(2024, 5, 24, 9, 26, 53)


def _channels(n: int, decimals: int | None, seed: int = 0) -> list[ChannelSpec]:
    rng = np.random.default_rng(seed)
    return [
        ChannelSpec("P1", "bar", rng.uniform(0.0, 600e5, n), logger_id="A", decimals=decimals),
        ChannelSpec("T", "°C", rng.uniform(273.15, 373.15, n), logger_id="B", decimals=decimals),
        ChannelSpec("F", "N", rng.uniform(-2e6, 2e6, n), decimals=decimals),
    ]


HYDAC_DIALECTS = [
    # the two exports the issue names: tab / UTF-16 / point, semicolon / decimal comma
    Dialect(encoding="utf-16", separator="\t", decimal=".", time_format="clock",
            line_end="\r\n"),
    Dialect(encoding="utf-8", separator=";", decimal=",", time_format="clock"),
    Dialect(encoding="cp1252", separator=";", decimal=",", thousands=".", time_format="clock",
            date_format="%Y-%m-%d", line_end="\r\n"),
    Dialect(encoding="utf-8-sig", separator=",", decimal=".", time_format="clock", quote=True),
    Dialect(encoding="utf-16", separator="\t", decimal=",", time_format="clock", quote=True),
    Dialect(encoding="utf-8", separator=";", decimal=",", time_format="s", quote=True),
    Dialect(encoding="utf-16-le", separator="\t", decimal=".", thousands=",",
            time_format="datetime", quote=True, date_format="%m/%d/%Y"),
    Dialect(encoding="utf-8", separator=";", decimal=",", time_format="date+time", quote=True),
]


@pytest.mark.parametrize("decimals", [4, None])
@pytest.mark.parametrize("dialect", HYDAC_DIALECTS,
                         ids=[f"{d.encoding}|{d.separator!r}|{d.decimal}|{d.thousands!r}|"
                              f"{d.time_format}|q={d.quote}" for d in HYDAC_DIALECTS])
def test_round_trip_clock_and_quoted(tmp_path: Path, dialect: Dialect, decimals) -> None:
    n = 500
    t = np.arange(n) * 1e-4
    chans = _channels(n, decimals)
    path = tmp_path / "run.txt"
    write_hydac(path, t, chans, dialect=dialect, start_time=START + timedelta(microseconds=100),
                time_decimals=4 if decimals else None)
    m = read_hydac(path)
    assert m.dialect == dialect
    assert m.repairs == []
    np.testing.assert_allclose(m.time, t, rtol=0, atol=1e-9)
    tol = 0.5 * 10.0 ** -decimals if decimals else 0.0
    for spec, ch in zip(chans, m.channels, strict=True):
        written = units.from_si(spec.values_si, spec.unit)
        np.testing.assert_allclose(units.from_si(ch.values, spec.unit), written, rtol=1e-13,
                                   atol=tol * 1.000001)
    assert m.start_time == START + timedelta(microseconds=100)
    assert m.sample_period == pytest.approx(1e-4)


def test_hydac_clock_export_as_the_device_writes_it(tmp_path: Path) -> None:
    # HMGWIN-style: the date in the header block, the clock time in the first column
    text = (
        "Gerät\tHMG 4000\r\n"
        "Datum\t24.05.2024\r\n"
        "Uhrzeit\t09:26:53\r\n"
        "Abtastrate\t10 kHz\r\n"
        "\r\n"
        "Time\tA: P1 [bar]\tB: P2 [bar]\r\n"
        + "".join(f"09:26:53.{k + 1:04d}\t{10 + k}.5\t{k}.25\r\n" for k in range(12))
    )
    m = read_hydac(text_file(tmp_path / "hmg.txt", text, "utf-16"))
    assert m.dialect.time_format == "clock" and m.dialect.encoding == "utf-16"
    assert m.start_time == datetime(2024, 5, 24, 9, 26, 53, 100)
    np.testing.assert_allclose(m.time, np.arange(12) * 1e-4, atol=1e-9)
    np.testing.assert_allclose(m.channel("P1").values, (10.5 + np.arange(12)) * 1e5)
    # semicolon / decimal comma, numbers in quotes
    text = (
        "Start;24.05.2024 09:26:53\n\n"
        '"Time";"A: P1 [bar]"\n'
        + "".join(f'"09:26:53,{k + 1:04d}";"{10 + k},5"\n' for k in range(12))
    )
    m = read_hydac(text_file(tmp_path / "q.csv", text))
    assert m.dialect.quote and m.dialect.decimal == ","
    np.testing.assert_allclose(m.channel("P1").values, (10.5 + np.arange(12)) * 1e5)


def test_clock_with_another_decimal_mark_than_the_values(tmp_path: Path) -> None:
    text = "Date;24.05.2024\n\nTime;P1 [bar]\n" + "".join(
        f"09:26:53.{k:04d};{k},5\n" for k in range(8))
    m = read_hydac(text_file(tmp_path / "mixed.csv", text))
    np.testing.assert_allclose(m.time, np.arange(8) * 1e-4, atol=1e-9)
    np.testing.assert_allclose(m.channel("P1").values, (np.arange(8) + 0.5) * 1e5)


@pytest.mark.parametrize("time_format", ["clock", "datetime", "date+time"])
def test_midnight_roll_over(tmp_path: Path, time_format: str) -> None:
    start = datetime(2024, 12, 31, 23, 59, 59, 999000)
    n = 40  # 4 ms: crosses midnight after 10 samples (and into a new year)
    t = np.arange(n) * 1e-4
    d = Dialect(time_format=time_format)  # type: ignore[arg-type]
    path = tmp_path / "midnight.csv"
    write_hydac(path, t, _channels(n, 3), dialect=d, start_time=start, time_decimals=4)
    lines = path.read_text().splitlines()
    assert any(ln.startswith("23:59:59,9999") or "23:59:59,9999" in ln for ln in lines)
    assert any("00:00:00,0000" in ln for ln in lines)
    m = read_hydac(path, chunk_bytes=256)  # the roll-over also across chunk boundaries
    np.testing.assert_allclose(m.time, t, atol=1e-9)
    assert m.start_time == start


def test_clock_going_back_and_bad_clocks_name_the_line(tmp_path: Path) -> None:
    head = "Start;24.05.2024 09:26:53\n\nTime;P1 [bar]\n"
    rows = [f"09:26:53,{k:04d};1,5" for k in range(8)]
    back = rows.copy()
    back[5] = "09:26:52,0000;1,5"  # one second back: not a midnight
    with pytest.raises(LoggerFileError, match="goes back") as info:
        read_hydac(text_file(tmp_path / "back.csv", head + "\n".join(back) + "\n"))
    assert info.value.line == 9
    bad = rows.copy()
    bad[6] = "25:26:53,0006;1,5"
    with pytest.raises(LoggerFileError, match="time of day") as info:
        read_hydac(text_file(tmp_path / "bad.csv", head + "\n".join(bad) + "\n"))
    assert info.value.line == 10 and "bad.csv" in str(info.value)


def test_misplaced_quotes_name_the_line(tmp_path: Path) -> None:
    head = 'Time [s];P1 [bar];P2 [bar]\n'
    rows = [f'"0,{k:04d}";"{k},5";"1,0"' for k in range(8)]
    rows[4] = '"0,0004";"4",5";"1,0"'
    with pytest.raises(LoggerFileError, match="double quote") as info:
        read_hydac(text_file(tmp_path / "q.csv", head + "\n".join(rows) + "\n"))
    assert info.value.line == 6


@pytest.mark.parametrize("dialect", [
    Dialect(separator=";", decimal=",", thousands=".", time_format="s", quote=True),
    Dialect(separator="\t", decimal=".", thousands="'", time_format="clock", line_end="\r\n"),
    Dialect(separator=";", decimal=",", time_format="date+time"),
    Dialect(separator=",", decimal=".", time_format="datetime", date_format="%Y-%m-%d"),
])
def test_compiled_writer_writes_the_python_writers_text(tmp_path: Path, dialect) -> None:
    n = 3000
    t = np.arange(n) * 1e-4 + 0.01
    rng = np.random.default_rng(7)
    chans = [ChannelSpec("P1", "bar", rng.uniform(-5e5, 6e7, n), decimals=3),
             ChannelSpec("F", "N", rng.uniform(-2e7, 2e7, n), decimals=1),
             ChannelSpec("x", "mm", rng.uniform(-1, 1, n), decimals=6),
             ChannelSpec("k", "1", rng.integers(-9999, 9999, n).astype(float), decimals=0)]
    start = datetime(2024, 2, 28, 23, 59, 59, 900000)
    assert hydac_textfmt.AVAILABLE  # numba is a requirement of the project
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    fast, slow = tmp_path / "a" / "run.csv", tmp_path / "b" / "run.csv"
    write_hydac(fast, t, chans, dialect=dialect, start_time=start, time_decimals=4)
    write_hydac(slow, t, chans, dialect=dialect, start_time=start, time_decimals=4,
                engine="python")
    assert fast.read_bytes() == slow.read_bytes()


def test_clock_times_without_a_date_keep_relative_time_and_say_so(tmp_path: Path) -> None:
    text = "Time;P1 [bar]\n" + "".join(f"23:59:59,{9995 + k:04d};1,5\n" for k in range(5))
    text += "".join(f"00:00:00,{k:04d};2,5\n" for k in range(5))
    m = read_hydac(text_file(tmp_path / "nodate.csv", text))
    assert m.start_time is None
    assert any("without a date" in n for n in m.notes)
    np.testing.assert_allclose(m.time, np.arange(10) * 1e-4, atol=1e-9)  # across midnight
