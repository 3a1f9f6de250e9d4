"""Log formats a drive writes (imekf.logs.log_format through read_log): two phase currents,
duty cycles with u_dc, per-unit and count channels with their scaling, and what is refused,
named by file, column and row."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.errors import InputDataError
from imekf.logs.log_format import (
    Channel,
    LogFormat,
    log_format_toml,
    logged_values,
    read_log_format,
)
from imekf.logs.reading import read_log

N = 20
T = 1e-4


def _signals(n: int = N) -> dict[str, np.ndarray]:
    """SI quantities of a 50 Hz drive: phase currents (A), duty cycles, u_dc (V)."""
    t = np.arange(n) * T
    angle = 2 * math.pi * 50.0 * t
    i_a = 5.0 * np.cos(angle)
    i_b = 5.0 * np.cos(angle - 2 * math.pi / 3)
    d = [0.5 + 0.4 * np.cos(angle - 2 * math.pi * k / 3) for k in range(3)]
    return {"t": t, "d_a": d[0], "d_b": d[1], "d_c": d[2], "u_dc": np.full(n, 540.0),
            "i_a": i_a, "i_b": i_b}


def _write(path, columns) -> None:
    names = list(columns)
    rows = zip(*columns.values(), strict=True)
    path.write_text("\n".join([",".join(names)] + [",".join(repr(v.item()) for v in row)
                                                    for row in rows]) + "\n")


def test_duty_cycles_and_two_phase_currents_are_recognised_by_name(tmp_path):
    signals = _signals()
    _write(tmp_path / "log.csv", signals)
    log = read_log(tmp_path / "log.csv")
    assert log.stator_voltage is None
    np.testing.assert_array_equal(log.duty_cycles[:, 1], signals["d_b"])
    np.testing.assert_array_equal(log.dc_link_voltage, 540.0)
    # alpha = i_a, beta = (i_a + 2 i_b) / sqrt(3) for i_c = -i_a - i_b
    np.testing.assert_allclose(log.stator_current[:, 0], signals["i_a"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(log.stator_current[:, 1],
                               (signals["i_a"] + 2 * signals["i_b"]) / math.sqrt(3),
                               rtol=0, atol=1e-14)
    np.testing.assert_array_equal(log.phase_current[:, 2], -signals["i_a"] - signals["i_b"])
    assert log.layout.startswith("duty cycles d_a, d_b, d_c with u_dc; two phase")


def test_two_phase_currents_beside_alpha_beta_voltages(tmp_path):
    signals = _signals()
    columns = {"t": signals["t"], "u_alpha": 100 * signals["d_a"], "u_beta": 0 * signals["t"],
               "i_a": signals["i_a"], "i_b": signals["i_b"]}
    _write(tmp_path / "log.csv", columns)
    log = read_log(tmp_path / "log.csv")
    np.testing.assert_array_equal(log.stator_voltage[:, 0], columns["u_alpha"])
    assert log.duty_cycles is None and log.phase_current is None


def _dsp_format(**table) -> LogFormat:
    gain = 20.0 / 4096
    channels = {"t": Channel("t", "time"),
                "i_a": Channel("i_a", "IA", gain, 2048.0, "counts"),
                "i_b": Channel("i_b", "IB", gain, 2048.0, "counts"),
                **{f"d_{x}": Channel(f"d_{x}", f"CMP{x.upper()}", 1 / 3750, 0.0, "counts")
                   for x in "abc"},
                "u_dc": Channel("u_dc", "VDC", 0.25, 0.0, "counts")}
    return LogFormat(channels=channels, adc_bits=12, timer_period=3750.0, **table)


def test_counts_written_and_read_back_give_the_quantised_values(tmp_path):
    fmt = _dsp_format()
    signals = _signals()
    raw = logged_values(signals, fmt)
    assert raw["IA"].dtype == np.int64 and raw["CMPA"].dtype == np.int64
    _write(tmp_path / "dsp.csv", raw)
    log = read_log(tmp_path / "dsp.csv", log_format=fmt)
    gain = 20.0 / 4096  # independent: the nearest count, then its value
    np.testing.assert_allclose(log.phase_current[:, 0],
                               gain * np.round(signals["i_a"] / gain), rtol=0, atol=1e-15)
    np.testing.assert_allclose(log.duty_cycles[:, 2],
                               np.round(signals["d_c"] * 3750) / 3750, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(log.dc_link_voltage, 540.0)


def test_a_toml_table_reads_as_the_format_it_was_written_from(tmp_path):
    fmt = _dsp_format(voltage_errors={"dead_time": 2e-6}, time_tolerance=0.01)
    (tmp_path / "f.toml").write_text(log_format_toml(fmt, "a DSP's log"))
    back = read_log_format(tmp_path / "f.toml")
    assert back.channels == fmt.channels and back.adc_bits == 12
    assert back.timer_period == 3750 and back.voltage_errors == {"dead_time": 2e-6}
    assert back.time_tolerance == 0.01


def test_per_unit_channels_take_the_table_s_base_values(tmp_path):
    (tmp_path / "f.toml").write_text(
        '[log]\nvoltage_base = 311.0\ncurrent_base = 10.0\n[log.columns]\n'
        'u_alpha = { column = "ua_pu", unit = "pu" }\n'
        'u_beta = { column = "ub_pu", unit = "pu", scale = 100.0 }\n'
        'i_alpha = { column = "ia", unit = "pu" }\ni_beta = { column = "ib", unit = "pu" }\n')
    fmt = read_log_format(tmp_path / "f.toml")
    n = 12
    _write(tmp_path / "log.csv", {"t": np.arange(n) * T, "ua_pu": np.full(n, 0.5),
                                  "ub_pu": np.full(n, -0.25), "ia": np.full(n, 0.125),
                                  "ib": np.full(n, 2.0)})
    log = read_log(tmp_path / "log.csv", log_format=fmt)
    np.testing.assert_array_equal(log.stator_voltage[0], [155.5, -25.0])
    np.testing.assert_array_equal(log.stator_current[0], [1.25, 20.0])


@settings(max_examples=40, deadline=None)
@given(scale=st.floats(1e-4, 1e4), offset=st.floats(-1e4, 1e4),
       values=st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=20))
def test_logged_then_physical_is_the_identity(scale, offset, values):
    fmt = LogFormat(channels={"u_alpha": Channel("u_alpha", "x", scale, offset, "V")})
    physical = np.array(values)
    raw = fmt.logged("u_alpha", physical)
    back = fmt.physical("u_alpha", raw, "x", "log", str)
    np.testing.assert_allclose(back, physical, rtol=1e-9,
                               atol=1e-9 * (abs(offset) * scale + 1.0))


# --------------------------------------------------------------------------- refused


def _refused(tmp_path, columns, fmt=None, **options) -> str:
    _write(tmp_path / "log.csv", columns)
    with pytest.raises(InputDataError) as excinfo:
        read_log(tmp_path / "log.csv", log_format=fmt, **options)
    text = str(excinfo.value)
    assert "\n" not in text and text.startswith(str(tmp_path / "log.csv"))
    return text


def test_a_count_out_of_range_names_column_and_row(tmp_path):
    fmt = _dsp_format()
    raw = logged_values(_signals(), fmt)
    raw["IB"][6] = 4096
    text = _refused(tmp_path, raw, fmt)
    assert "column 'IB', data row 7 (line 8)" in text
    assert "count 4096 is out of range 0 .. 4095" in text


def test_a_compare_count_beyond_the_timer_period_is_refused(tmp_path):
    fmt = _dsp_format()
    raw = logged_values(_signals(), fmt)
    raw["CMPC"][3] = 3751
    text = _refused(tmp_path, raw, fmt)
    assert "column 'CMPC', data row 4 (line 5)" in text and "timer_period" in text


def test_a_fraction_in_a_counts_column_is_refused(tmp_path):
    fmt = _dsp_format()
    raw = {k: v.astype(float) for k, v in logged_values(_signals(), fmt).items()}
    raw["IA"][2] = 2050.5
    assert "column 'IA', data row 3 (line 4): value 2050.5 is not a whole count" in _refused(
        tmp_path, raw, fmt)


def test_a_duty_cycle_above_one_is_refused(tmp_path):
    signals = _signals()
    signals["d_a"][9] = 1.25
    assert "column 'd_a', data row 10 (line 11): duty cycle 1.25 is outside 0 .. 1" in _refused(
        tmp_path, signals)


def test_a_dc_link_voltage_of_zero_is_refused(tmp_path):
    signals = _signals()
    signals["u_dc"][0] = 0.0
    assert "column 'u_dc', data row 1 (line 2): DC-link voltage 0 V is not positive" in _refused(
        tmp_path, signals)


def test_a_mapped_column_missing_from_the_file_names_it_and_the_map(tmp_path):
    fmt = _dsp_format()
    raw = logged_values(_signals(), fmt)
    raw["ia"] = raw.pop("IA")
    text = _refused(tmp_path, raw, fmt)
    assert "column 'IA' (did you mean 'ia'?) of i_a in the log format is not in the" in text


def test_a_missing_dc_link_voltage_is_named(tmp_path):
    signals = _signals()
    del signals["u_dc"]
    text = _refused(tmp_path, signals)
    assert "missing column 'u_dc'" in text and "'d_a', 'd_b', 'd_c', 'u_dc'" in text


def test_a_jittered_clock_is_accepted_within_the_tolerance_and_refused_beyond(tmp_path):
    signals = _signals()
    rng = np.random.default_rng(3)
    signals["t"] = signals["t"] + rng.uniform(-0.004, 0.004, N) * T  # steps within 0.8 %
    _write(tmp_path / "log.csv", signals)
    log = read_log(tmp_path / "log.csv", time_tolerance=0.01)
    assert log.sample_period == pytest.approx((signals["t"][-1] - signals["t"][0]) / (N - 1),
                                              rel=1e-12)
    text = _refused(tmp_path, signals)  # the default 1e-3
    assert "column 't'" in text and "uniformly sampled" in text


@pytest.mark.parametrize("toml, words", [
    ('[log.columns]\ni_x = "ix"\n', "unknown quantity 'i_x'"),
    ('[log.columns]\nu_alpha = { column = "ua", unit = "pu" }\n',
     'u_alpha: unit "pu" needs scale (the base value, V) or [log] voltage_base'),
    ('[log.columns]\ni_a = { column = "ia", unit = "counts" }\n',
     'i_a: unit "counts" needs scale (the A per count)'),
    ('[log.columns]\ni_a = { column = "ia", unit = "mA" }\n', "use 'A', 'pu' or 'counts'"),
    ('[log.columns]\ni_a = { column = "ia", scale = 0.0 }\n', "scale must not be zero"),
    ('[log.columns]\ni_a = "x"\ni_b = "x"\n', "column 'x' is mapped to two quantities"),
    ('[log]\ntime_tolerance = 0.9\n', "time_tolerance = 0.9: give 0 to 0.5"),
    ('[log]\ndead_time = "2us"\n', "dead_time"),
    ('[ekf]\n', "no [log] table"),
])
def test_a_bad_log_format_file_names_the_key(tmp_path, toml, words):
    path = tmp_path / "f.toml"
    path.write_text(toml.replace("[log.columns]", "[log]\n[log.columns]")
                    if toml.startswith("[log.columns]") else toml)
    with pytest.raises(InputDataError) as excinfo:
        read_log_format(path)
    text = str(excinfo.value)
    assert "\n" not in text and str(path) in text and words in text
