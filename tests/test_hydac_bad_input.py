"""Bad logger files end in LoggerFileError naming file and line, or in a reported repair."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydac_helpers import GOOD, text_file, write_rig_file
from hydraulic_sim_pkg.errors import LoggerFileError
from hydraulic_sim_pkg.io.hydac import HydacFile, read_hydac

# GOOD: header lines 1-7, column header line 8, data lines 9-14
HEAD, DATA = GOOD.split("Time [s]", 1)
HEAD += "Time [s]"


def _with_data_line(line_no: int, text: str) -> str:
    lines = GOOD.split("\n")
    lines[line_no - 1] = text
    return "\n".join(lines)


def _error(tmp_path: Path, text: str, encoding: str = "utf-8", **kw) -> LoggerFileError:
    path = text_file(tmp_path / "bad.csv", text, encoding)
    with pytest.raises(LoggerFileError) as info:
        read_hydac(path, **kw)
    assert str(path) in str(info.value)
    return info.value


def test_truncated_last_line_is_dropped_and_reported(tmp_path: Path) -> None:
    path = text_file(tmp_path / "cut.csv", GOOD + "0,0006;18,")
    m = read_hydac(path)
    assert m.n_samples == 6
    assert len(m.repairs) == 1 and "line 15" in m.repairs[0] and "no line end" in m.repairs[0]
    np.testing.assert_allclose(m.channel("P1").values[-1], 17.5e5)


def test_truncated_last_line_in_written_file(tmp_path: Path) -> None:
    path = tmp_path / "w.csv"
    write_rig_file(path, n=300)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) - 7])  # cut inside the last line
    m = read_hydac(path)
    assert m.n_samples == 299 and m.repairs


@pytest.mark.parametrize(
    ("line", "text", "expect"),
    [
        (11, "0,0002;;40,2", "missing value in column 'A: P1 [bar]'"),
        (11, "0,0002;14,5", "2 fields, expected 3"),
        (11, "0,0002;14,5;40,2;1", "4 fields, expected 3"),
        (12, "0,0003;abc;40,3", "non-numeric cell 'abc'"),
        (12, "0,0003;NaN;40,3", "'NaN' in column 'A: P1 [bar]' (expected a finite number)"),
        (12, "0,0003;inf;40,3", "expected a finite number"),
        (12, "0,0003;1e999;40,3", "out of range"),
        (12, "0,0003;15.5;40,3", "'.' in a file whose decimal mark is ','"),
        (12, "0,0003;1 5;40,3", "non-numeric cell '1 5'"),
        (10, "", "blank line inside the data block"),
    ],
)
def test_bad_cells_name_the_line(tmp_path: Path, line: int, text: str, expect: str) -> None:
    err = _error(tmp_path, _with_data_line(line, text))
    assert err.line == line
    assert expect in str(err)


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        ("0,0003;;40,3", "missing value in column 'A: P1 [bar]' (expected a number) at time "
         "0.0003 s"),
        ("0,0003;OVL;40,3", "non-numeric cell 'OVL' in column 'A: P1 [bar]'"),
        ("0,0003;15,5", "2 fields, expected 3"),
    ],
)
def test_bad_cells_name_the_channel_and_the_time(tmp_path: Path, text: str, expect: str
                                                 ) -> None:
    # a logger's user looks a bad value up by its moment in the record (the line alone
    # needs an editor that counts lines of a file of millions)
    err = _error(tmp_path, _with_data_line(12, text))
    assert err.line == 12 and expect in str(err) and "at time 0.0003 s" in str(err)


def test_a_bad_cell_of_a_clock_time_file_names_the_clock_time(tmp_path: Path) -> None:
    text = GOOD.replace("Time [s]", "Time").replace("0,000", "14:03:12,000")
    err = _error(tmp_path, text.replace("14:03:12,0003;15,5", "14:03:12,0003;OVL"))
    assert err.line == 12 and "'OVL' in column 'A: P1 [bar]'" in str(err)
    assert "at time 14:03:12,0003" in str(err)


def test_duplicated_time_stamp(tmp_path: Path) -> None:
    err = _error(tmp_path, _with_data_line(12, "0,0002;15,5;40,3"))
    assert err.line == 12 and "repeats" in str(err)


def test_non_monotonic_time(tmp_path: Path) -> None:
    err = _error(tmp_path, _with_data_line(13, "0,0001;16,5;40,4"))
    assert err.line == 13 and "goes back" in str(err)


def test_error_found_in_a_later_chunk(tmp_path: Path) -> None:
    path = tmp_path / "long.csv"
    write_rig_file(path, n=3000)
    lines = path.read_text().split("\n")
    lines[2500] = lines[2500].replace(";", ";x", 1)
    path.write_text("\n".join(lines))
    with pytest.raises(LoggerFileError) as info:
        read_hydac(path, chunk_bytes=8192)
    assert info.value.line == 2501 and "non-numeric" in str(info.value)


def test_bad_thousands_grouping(tmp_path: Path) -> None:
    good = "Time [s];P1 [bar];F [N]\n" + "".join(
        f"0,{k:04d};1{k},5;1.234.56{k},5\n" for k in range(6)
    )
    assert read_hydac(text_file(tmp_path / "ok.csv", good)).channel("F").values[0] == 1234560.5
    bad = good.replace("1.234.563,5", "12.34.563,5")
    err = _error(tmp_path, bad)
    assert err.line == 5 and "thousands separator" in str(err)


def test_unknown_unit(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD.replace("Temp [°C]", "Temp [furlong]"))
    assert err.line == 8 and "unknown unit 'furlong'" in str(err)


def test_missing_unit(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD.replace("Temp [°C]", "Temp"))
    assert err.line == 8 and "has no unit" in str(err)


def test_not_a_time_column(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD.replace("Time [s]", "Index [1]"))
    assert err.line == 8 and "not a time column" in str(err)


def test_period_disagrees_with_time_column(tmp_path: Path) -> None:
    err = _error(tmp_path, GOOD.replace("0,1 ms", "1 ms"))
    assert err.line == 5 and "sampling period" in str(err)


@pytest.mark.parametrize("content", [b"", b"\n\n  \n"])
def test_empty_file(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "empty.csv"
    path.write_bytes(content)
    with pytest.raises(LoggerFileError, match="empty file") as info:
        read_hydac(path)
    assert info.value.line == 1


def test_header_only(tmp_path: Path) -> None:
    err = _error(tmp_path, HEAD + ";A: P1 [bar];Temp [°C]\n")
    assert "no data lines" in str(err)


def test_binary_file(tmp_path: Path) -> None:
    path = tmp_path / "data.bin"
    path.write_bytes(bytes(range(256)) * 64)
    with pytest.raises(LoggerFileError, match=r"binary|NUL|neither UTF-8"):
        read_hydac(path)


def test_binary_garbage_in_the_data(tmp_path: Path) -> None:
    err = _error(tmp_path, _with_data_line(13, "0,0004;\x01\x02;40,4"))
    assert err.line == 13


def test_utf16_errors_keep_line_numbers(tmp_path: Path) -> None:
    err = _error(tmp_path, _with_data_line(12, "0,0003;abc;40,3"), encoding="utf-16")
    assert err.line == 12


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(LoggerFileError, match="cannot open"):
        read_hydac(tmp_path / "nope.csv")


def test_file_larger_than_memory_is_refused_then_streamed(tmp_path: Path) -> None:
    path = tmp_path / "huge.csv"
    write_rig_file(path, n=2000)
    with pytest.raises(LoggerFileError, match=r"available \(read it in blocks"):
        read_hydac(path, memory_limit=10_000)
    rows = sum(b.time.size for b in HydacFile(path).blocks(chunk_bytes=16_384))
    assert rows == 2000


def test_blank_lines_at_the_end_are_ignored(tmp_path: Path) -> None:
    m = read_hydac(text_file(tmp_path / "t.csv", GOOD + "\n\n\r\n"))
    assert m.n_samples == 6 and any("blank lines" in n for n in m.notes)
