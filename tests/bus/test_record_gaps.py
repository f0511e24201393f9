"""The recorder's gap detector on sequences of ticks and samples (its clock inputs given, no bus)."""

from tplfd.record.gaps import GapDetector

MS = 1_000_000
EPOCH = 1_800_000_000_000 * MS


def ticks(detector: GapDetector, start_ms: int, end_ms: int, connected: bool) -> list:
    """The gaps reported over ticks every 25 ms from ``start_ms`` to ``end_ms`` (excluded), the
    session ``connected`` or not (wall and monotonic clocks alike)."""
    gaps = []
    for t in range(start_ms, end_ms, 25):
        gaps += detector.on_tick(EPOCH + t * MS, t * MS, connected)
    return gaps


def test_a_lost_session_is_a_gap_from_the_last_tick_that_saw_it_to_the_one_that_sees_it_again():
    detector = GapDetector(threshold_s=1.0)
    gaps = ticks(detector, 0, 125, True) + ticks(detector, 125, 3000, False) + ticks(detector, 3000, 3100, True)
    assert len(gaps) == 1
    assert gaps[0].start_ns == EPOCH + 100 * MS          # samples published after 100 ms may be lost
    assert gaps[0].end_ns == EPOCH + 3000 * MS
    assert "session to the router was lost" in gaps[0].cause


def test_a_session_lost_before_the_first_tick_saw_it_starts_at_that_tick():
    detector = GapDetector(threshold_s=1.0)
    gaps = ticks(detector, 0, 2500, False) + ticks(detector, 2500, 2550, True)
    assert [(g.start_ns, g.end_ns) for g in gaps] == [(EPOCH, EPOCH + 2500 * MS)]


def test_a_stream_silence_within_a_lost_session_is_not_reported_again():
    detector = GapDetector(threshold_s=1.0, streams=("tplfd/c/robot/state",))
    detector.on_sample("tplfd/c/robot/state", EPOCH + 90 * MS)
    gaps = ticks(detector, 0, 125, True) + ticks(detector, 125, 3000, False)
    detector.on_sample("tplfd/c/robot/state", EPOCH + 3010 * MS)
    gaps += ticks(detector, 3000, 3100, True)
    assert len(gaps) == 1 and "session" in gaps[0].cause
