"""Percentile summaries: seconds in, microseconds out, None when there is nothing to summarise."""

from fvs_rsi.stats import summary_us


def test_keys_units_and_values():
    out = summary_us([i * 1e-6 for i in range(1, 1001)])  # 1..1000 µs
    assert list(out) == ["p50", "p99", "p999", "max"]
    assert out["p50"] == 500.5 and out["max"] == 1000.0
    assert 990.0 <= out["p99"] <= 991.0


def test_custom_percentiles_and_no_samples():
    assert list(summary_us([1e-6], (50.0, 99.0))) == ["p50", "p99", "max"]
    assert summary_us([]) == {"p50": None, "p99": None, "p999": None, "max": None}
