"""Lost-message accounting from publisher-side sequence numbers, ROS-free.

The rmw (Fast DDS here) gives each received sample the writer's sequence number
(rmw_message_info_t.publication_sequence_number: 1, 2, 3, ... per publisher). A jump
from s to s + k + 1 means k samples that publisher sent never reached the recorder.
Samples sent before the subscription matched (the first sequence number seen > 1) are
counted apart as ``before_match``, not as lost. With several publishers on one topic the
numbers interleave; since the sample does not say which publisher sent it (rclpy does
not expose the publisher GID), each sample is assigned to the stream whose last number is
the largest one below it, at most ``publishers`` streams: exact without loss, a close
estimate otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SequenceTracker:
    publishers: int = 1
    lost: int = 0
    before_match: int = 0
    duplicates: int = 0
    unavailable: int = 0  # samples without a sequence number (rmw did not give one)
    _last: list[int] = field(default_factory=list)

    def add(self, seq: int | None) -> int:
        """Account one sample; returns how many were lost just before it."""
        last = self._last
        if len(last) == 1 and seq == last[0] + 1:  # the common case, kept cheap
            last[0] = seq
            return 0
        if seq is None or seq <= 0 or seq >= (1 << 63):
            self.unavailable += 1
            return 0
        below = [i for i, last in enumerate(self._last) if last < seq]
        best = max(below, key=lambda j: self._last[j]) if below else -1
        gap = seq - self._last[best] - 1 if below else -1
        if len(self._last) < max(1, self.publishers) and (not below or gap > 0):
            self._last.append(seq)  # a publisher's first sample
            self.before_match += seq - 1
            return 0
        if not below:
            self.duplicates += 1
            return 0
        self._last[best] = seq
        self.lost += gap
        return gap
