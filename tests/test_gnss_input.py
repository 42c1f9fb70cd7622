"""GNSS input: a track CSV and an NMEA 0183 log read as fixes on module time."""

import datetime as dt

import numpy as np
import pynmea2
import pytest

from host_stack.gnss_input import CSV_SIGMA_H, UERE_M, read_fixes


def _gga(t: dt.time, lat: float, lon: float, alt: float, sep: float, hdop: float, qual: int = 1) -> str:
    def dm(x: float, width: int) -> str:  # degrees and decimal minutes, as NMEA writes them
        d = int(abs(x))
        return f"{d:0{width}d}{(abs(x) - d) * 60:07.4f}"

    return str(pynmea2.GGA("GP", "GGA", (t.strftime("%H%M%S.00"), dm(lat, 2), "N" if lat >= 0 else "S",
                                         dm(lon, 3), "E" if lon >= 0 else "W", str(qual), "08", f"{hdop:.1f}",
                                         f"{alt:.2f}", "M", f"{sep:.2f}", "M", "", "")))


def _rmc(t: dt.time, date: dt.date, lat: float, lon: float, status: str = "A") -> str:
    return str(pynmea2.RMC("GP", "RMC", (t.strftime("%H%M%S.00"), status, "3246.0000", "N", "03503.0000", "E",
                                         "0.0", "0.0", date.strftime("%d%m%y"), "", "")))


def test_a_track_csv_gives_its_fixes_on_module_time(tmp_path):
    path = tmp_path / "gnss.csv"
    path.write_text("t_s,lat_deg,lon_deg,h_m\n0.0,32.5,35.0,10.0\n0.2,32.5001,35.0002,10.5\n")
    fixes, counts = read_fixes(path, time_offset=1.5)
    assert counts == {"fixes": 2, "invalid": 0, "unreadable": 0}
    assert [f.t for f in fixes] == [1.5, 1.7]
    assert np.isclose(fixes[1].lat, np.deg2rad(32.5001)) and np.isclose(fixes[1].lon, np.deg2rad(35.0002))
    assert fixes[1].alt == 10.5 and fixes[0].sigma_h == CSV_SIGMA_H


def test_nmea_gga_gives_position_height_and_accuracy_rmc_the_date(tmp_path):
    """Height above the ellipsoid is the altitude plus the geoid separation; the sigma is HDOP times
    the range error; module time counts from the first fix, plus the offset."""
    day = dt.date(2026, 5, 1)
    lines = [_rmc(dt.time(12, 0, 0), day, 32.77, 35.05),
             _gga(dt.time(12, 0, 0), 32.77, 35.05, 40.0, 18.0, 0.8),
             _gga(dt.time(12, 0, 1), -32.77, -35.05, 41.0, 18.0, 1.2),
             _gga(dt.time(12, 0, 2), 32.77, 35.05, 42.0, 18.0, 1.0, qual=0),  # no fix
             _rmc(dt.time(12, 0, 3), day, 32.77, 35.05, status="V"),  # no fix
             "$GPGGA,120004.00,3246.2000,N,03503.0000,E,1,08,0.9,40.0,M,18.0,M,,*00"]  # bad checksum
    path = tmp_path / "drive.nmea"
    path.write_text("\n".join(lines) + "\n")
    fixes, counts = read_fixes(path, time_offset=10.0)
    assert counts == {"fixes": 2, "invalid": 2, "unreadable": 1}
    assert [f.t for f in fixes] == [10.0, 11.0]
    assert np.isclose(np.rad2deg(fixes[0].lat), 32.77, atol=1e-6)
    assert np.isclose(np.rad2deg(fixes[1].lon), -35.05, atol=1e-6)
    assert fixes[0].alt == 58.0 and fixes[1].alt == 59.0
    assert np.isclose(fixes[0].sigma_h, UERE_M * 0.8) and np.isclose(fixes[1].sigma_h, UERE_M * 1.2)


def test_nmea_times_cross_midnight(tmp_path):
    lines = [_gga(dt.time(23, 59, 59), 32.77, 35.05, 40.0, 0.0, 1.0),
             _gga(dt.time(0, 0, 1), 32.77, 35.05, 40.0, 0.0, 1.0)]
    path = tmp_path / "night.nmea"
    path.write_text("\n".join(lines) + "\n")
    fixes, _ = read_fixes(path)
    assert [f.t for f in fixes] == [0.0, 2.0]


def test_a_file_without_a_fix_is_named(tmp_path):
    path = tmp_path / "empty.nmea"
    path.write_text(_gga(dt.time(1, 0, 0), 32.0, 35.0, 0.0, 0.0, 1.0, qual=0) + "\n")
    with pytest.raises(ValueError, match=r"empty\.nmea: no valid"):
        read_fixes(path)
