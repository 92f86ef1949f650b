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
    """Lay the recordings end to end on one sample axis, label every sample with its
    (recording, participant, segment), and check each window's samples carry one label."""
    labels, windows, offset, n_labels = [], [], 0, 0
    participants = {}
    for rec, (participant, gaps) in enumerate(recordings):
        t, bounds = 0.0, []
        for gap_s, dur in gaps:
            start_s = t + gap_s / rate
            bounds.append((start_s, start_s + dur / rate))
            t = start_s + dur / rate
        n = int(np.ceil(t * rate)) + 1
        owner = np.full(n, -1)
        for a, b in bounds:
            first, stop = segment_bounds(a, b, rate, n)
            assert (owner[first:stop] == -1).all(), "segments of one recording overlap"
            owner[first:stop] = n_labels
            participants[n_labels] = (rec, participant)
            windows += [(offset + int(s), n_labels) for s in window_starts(first, stop, length, stride)]
            n_labels += 1
        labels.append(owner)
        offset += n
    axis = np.concatenate(labels)
    for s, k in windows:
        assert (axis[s : s + length] == k).all(), (s, k, participants[k])
