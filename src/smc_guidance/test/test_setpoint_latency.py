"""SetpointLatency: latencies of the setpoints the PD took, against hand-counted numbers."""

from smc_guidance.setpoint_latency import SetpointLatency

MS = 1_000_000


def test_latency_is_first_use_minus_stamp_and_warns_only_above_the_level():
    latency = SetpointLatency(30 * MS)
    assert latency.summary() is None
    assert latency.add(100 * MS, 110 * MS) is None          # 10 ms
    assert latency.add(200 * MS, 230 * MS) is None          # 30 ms: at the level, no warning
    assert latency.add(300 * MS, 340 * MS) == 40 * MS       # above
    assert latency.add(400 * MS, 460 * MS) == 60 * MS
    assert latency.late == 2
    # median of 10, 30, 40, 60 = 35; p99 by linear interpolation: 40 + 0.97 * 20 = 59.4
    assert latency.summary() == ('setpoint latency over 4 setpoints: median 35 ms, p99 59 ms, '
                                 'max 60 ms of sim time; 2 above 30 ms')
