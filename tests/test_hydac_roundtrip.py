"""Writer -> reader round trips of HYDAC exports across dialects, and the basic read."""

from __future__ import annotations

import dataclasses
import itertools
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
from hydac_helpers import GOOD, text_file, write_rig_file
from hydraulic_sim_pkg.io.hydac import HydacFile, read_hydac
from hydraulic_sim_pkg.io.hydac_model import DATE_FORMATS, Dialect
from hydraulic_sim_pkg.io.hydac_writer import SYNTHETIC_COMMENT, write_measurement

from hydraulic_sim_pkg import units


def _dialects() -> list[Dialect]:
    out = []
    combos = itertools.product(
        ("utf-8", "utf-8-sig", "utf-16", "cp1252"),
        (";", ",", "\t"),
        (".", ","),
        ("", ".", ",", " ", "'"),
        ("s", "ms", "datetime", "date+time"),
    )
    for i, (enc, sep, dec, th, tf) in enumerate(combos):
        try:
            d = Dialect(
                encoding=enc,
                separator=sep,
                decimal=dec,
                thousands=th,
                time_format=tf,  # type: ignore[arg-type]
                date_format=DATE_FORMATS[i % len(DATE_FORMATS)],
                header_block=i % 3 != 0,
                line_end="\r\n" if i % 2 else "\n",
            )
        except ValueError:
            continue
        out.append(d)
    return out


DIALECTS = _dialects()


@pytest.mark.parametrize(
    "dialect",
    DIALECTS,
    ids=[
        f"{d.encoding}|{d.separator!r}|{d.decimal}|{d.thousands!r}|{d.time_format}|{d.header_block}"
        for d in DIALECTS
    ],
)
def test_round_trip(tmp_path: Path, dialect: Dialect) -> None:
    path = tmp_path / "run.csv"
    start = datetime(2024, 5, 24, 14, 3, 12, 250000)
    t, chans = write_rig_file(path, n=120, dialect=dialect, start_time=start)
    m = read_hydac(path)
    expected = dataclasses.replace(dialect, header_block=True)  # synthetic: a comment line
    if dialect.time_format in ("s", "ms") and not dialect.header_block:
        expected = dataclasses.replace(expected, date_format=m.dialect.date_format)
    assert m.dialect == expected
    assert m.repairs == []
    np.testing.assert_allclose(m.time, t, rtol=0, atol=1e-9)
    assert [c.info.unit for c in m.channels] == [c.unit for c in chans]
    for spec, ch in zip(chans, m.channels, strict=True):
        assert ch.values.dtype == np.float64
        np.testing.assert_allclose(ch.values, spec.values_si, rtol=1e-12, atol=1e-12)
    assert m.header.comment is not None and SYNTHETIC_COMMENT in m.header.comment
    if dialect.header_block or dialect.time_format in ("datetime", "date+time"):
        assert m.start_time == start
    assert m.sample_period == pytest.approx(1e-4)


def test_good_hand_written_file(tmp_path: Path) -> None:
    m = read_hydac(text_file(tmp_path / "a.txt", GOOD))
    assert m.header.device == "HMG 4000"
    assert m.header.serial_number == "12345678"
    assert m.header.measurement_name == "run 7"
    assert m.start_time == datetime(2024, 5, 24, 14, 3, 12)
    assert m.sample_period == pytest.approx(1e-4)
    p1 = m.channel("P1")
    assert p1.info.logger_id == "A" and p1.info.label == "A: P1" and p1.si_unit == "Pa"
    assert m.channel("a") is p1 and m.channel("A: P1") is p1
    np.testing.assert_allclose(
        p1.values, units.to_si(np.array([12.5, 13.5, 14.5, 15.5, 16.5, 17.5]), "bar")
    )
    np.testing.assert_allclose(m.channel("Temp").values, np.arange(6) * 0.1 + 313.15)
    assert m.dialect.separator == ";" and m.dialect.decimal == ","
    assert m.duration == pytest.approx(5e-4)


def test_header_variants(tmp_path: Path) -> None:
    text = (
        "Gerät: HMG 3010\n"
        "Abtastrate\t10 kHz\n"
        "Datum\t05/24/2024\n"
        "\n"
        "Zeit [ms]\tp1 (bar)\ts (mm)\tQ [L/min]\n"
        + "".join(f"{k * 0.1:.1f}\t{k}.5\t{k}\t{-(k + 0.25)}\n" for k in range(8))
    )
    m = read_hydac(text_file(tmp_path / "b.txt", text, "cp1252"))
    assert m.dialect.encoding == "cp1252" and m.dialect.separator == "\t"
    assert m.dialect.time_format == "ms" and m.dialect.date_format == "%m/%d/%Y"
    assert m.header.device == "HMG 3010"
    assert m.start_time == datetime(2024, 5, 24)
    np.testing.assert_allclose(m.time, np.arange(8) * 1e-4)
    np.testing.assert_allclose(m.channel("s").values, np.arange(8) * 1e-3)
    np.testing.assert_allclose(m.channel("Q").values, units.to_si(-(np.arange(8) + 0.25), "l/min"))


def test_units_row(tmp_path: Path) -> None:
    text = "Time;P1;T\ns;bar;°C\n" + "".join(f"{k / 1000};{k};20\n" for k in range(6))
    m = read_hydac(text_file(tmp_path / "u.csv", text))
    assert [c.unit for c in m.channels] == ["bar", "°C"]
    np.testing.assert_allclose(m.channel("P1").values, np.arange(6) * 1e5)


def test_ambiguous_date_is_noted(tmp_path: Path) -> None:
    text = "Start;03/04/2024 10:00:00\n\n" + GOOD.split("\n\n", 1)[1]
    m = read_hydac(text_file(tmp_path / "d.csv", text))
    assert m.start_time == datetime(2024, 4, 3, 10)
    assert any("DD/MM/YYYY" in n and "MM/DD/YYYY" in n for n in m.notes)


def test_chunked_equals_whole(tmp_path: Path) -> None:
    path = tmp_path / "big.csv"
    write_rig_file(path, n=5000)
    whole = read_hydac(path)
    small = read_hydac(path, chunk_bytes=4096)
    np.testing.assert_array_equal(whole.time, small.time)
    for a, b in zip(whole.channels, small.channels, strict=True):
        np.testing.assert_array_equal(a.values, b.values)
    blocks = list(HydacFile(path).blocks(chunk_bytes=4096))
    assert len(blocks) > 10 and sum(b.time.size for b in blocks) == 5000
    assert blocks[1].first_line == blocks[0].first_line + blocks[0].time.size


def test_write_measurement_back(tmp_path: Path) -> None:
    m = read_hydac(text_file(tmp_path / "a.txt", GOOD))
    out = tmp_path / "back.csv"
    write_measurement(out, m)
    m2 = read_hydac(out)
    np.testing.assert_allclose(m2.channel("P1").values, m.channel("P1").values, rtol=1e-12)
    assert m2.header.serial_number == "12345678" and m2.start_time == m.start_time
    assert SYNTHETIC_COMMENT in (m2.header.comment or "")


def test_compiled_parser_equals_general_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hydraulic_sim_pkg.io.hydac as hydac_mod
    from hydraulic_sim_pkg.io import hydac_fastparse
    from hydraulic_sim_pkg.io.hydac_writer import ChannelSpec, write_hydac

    n = 3000
    rng = np.random.default_rng(3)
    specs = [
        ChannelSpec("P1", "bar", rng.uniform(-1e5, 6e7, n), decimals=3),
        ChannelSpec("x", "mm", rng.uniform(-1, 1, n), decimals=6),
    ]
    path = tmp_path / "f.csv"
    write_hydac(path, np.arange(n) * 1e-4, specs, time_decimals=4)
    fast = read_hydac(path)
    if hydac_fastparse.AVAILABLE:
        raw = path.read_bytes()
        body = raw[raw.index(b"\n", raw.index(b"Time [")) + 1 :]
        assert hydac_fastparse.parse_numeric(body, ";", ",", 3) is not None
        for bad in (b"1;2\n", b"1;;2\n", b"1;2e3;4\n", b"1;2 ;3\n", b"1;-;3\n", b"1;2,3,4;5\n"):
            assert hydac_fastparse.parse_numeric(bad, ";", ",", 3) is None
    monkeypatch.setattr(hydac_mod, "parse_numeric", lambda *a: None)
    general = read_hydac(path)
    np.testing.assert_array_equal(fast.time, general.time)
    for a, b in zip(fast.channels, general.channels, strict=True):
        np.testing.assert_array_equal(a.values, b.values)
