from __future__ import annotations

import numpy as np
from approach_rl.ingest.windows import segment_bounds, window_starts
from hypothesis import given, settings
from hypothesis import strategies as st


def test_window_counts():
    assert list(window_starts(0, 1024, 1024, 256)) == [0]
    assert list(window_starts(0, 1023, 1024, 256)) == []
    assert list(window_starts(10, 10 + 1024 + 512, 1024, 256)) == [10, 266, 522]
    assert len(window_starts(0, 5760, 1024, 256)) == 19  # one demo activity: 3 min at 32 Hz


def test_segment_bounds_in_samples():
    assert segment_bounds(20.0, 140.0, 32.0, 10_000) == (640, 4480)
    assert segment_bounds(0.01, None, 32.0, 500) == (1, 500)  # first sample at or after start_s
    assert segment_bounds(0.0, 99.0, 10.0, 500) == (0, 500)  # clipped to the recording


# recordings, each a list of (participant, non-overlapping segments with gaps)
segments = st.lists(
    st.tuples(
        st.sampled_from(["P1", "P2", "P3"]),
        st.lists(st.tuples(st.integers(0, 400), st.integers(1, 3000)), min_size=1, max_size=5),
    ),
    min_size=1,
    max_size=4,
)


@settings(max_examples=200, deadline=None)
@given(recordings=segments, length=st.integers(1, 1024), stride=st.integers(1, 300), rate=st.sampled_from([10.0, 30.0, 32.0]))
def test_a_window_never_spans_two_segments_participants_or_recordings(recordings, length, stride, rate):
    owner = {}  # (recording, sample) -> (participant, segment)
    windows = []
    for rec, (participant, gaps) in enumerate(recordings):
        t, n = 0.0, 0
        bounds = []
        for gap_s, dur in gaps:
            start_s = t + gap_s / rate
            end_s = start_s + dur / rate
            bounds.append((start_s, end_s))
            t = end_s
        n = int(np.ceil(t * rate)) + 1
        for k, (a, b) in enumerate(bounds):
            first, stop = segment_bounds(a, b, rate, n)
            for i in range(first, stop):
                assert (rec, i) not in owner, "segments of one recording overlap"
                owner[(rec, i)] = (participant, k)
            for s in window_starts(first, stop, length, stride):
                windows.append((rec, participant, k, int(s)))
    for rec, participant, k, s in windows:
        labels = {owner.get((rec, i)) for i in range(s, s + length)}
        assert labels == {(participant, k)}
