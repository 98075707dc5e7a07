"""Sequence audit: what the publishers sent on a topic versus what reached the bag.

Every DDS data writer numbers its samples 1, 2, 3, ... (the publication sequence number, which
rclpy hands a subscription callback that takes ``(msg, info)`` as
``info['publication_sequence_number']``; Fast DDS fills it). The recorder stores that number in
each MCAP message's ``sequence`` field, so the audit can be rebuilt from the bag alone, also after
a crash. A topic can have several writers (``/hfd/diagnostics``: one per node) and the message
info carries no writer id, so the writers are reconstructed as *streams*: a number continues
the stream that ended just below it; a 1 starts a new writer; any other number is a gap in the
stream that ended highest below it (or, if none, a writer the recorder joined late). Per topic:

* ``published`` = sum over streams of the stream's last number, i.e. every sample the writers
  had sent up to the last one recorded, including any sent before the recorder subscribed;
* ``written`` = messages written to the bag; ``lost`` = ``published - written``.

With one writer per topic (every sampled topic of the contract) this is exact. Samples a writer
sends after the last recorded one cannot be seen by any subscriber-side audit.
"""
from __future__ import annotations

from typing import NamedTuple


class TopicAudit(NamedTuple):
    """Audit of one topic: counts of messages [1]."""

    published: int
    written: int
    writers: int

    @property
    def lost(self) -> int:
        """Messages published but not written [1]."""
        return self.published - self.written

    def as_dict(self) -> dict[str, int]:
        """Plain dict for JSON/YAML metadata."""
        return {'published': self.published, 'written': self.written, 'lost': self.lost,
                'writers': self.writers}


class SequenceAudit:
    """Running audit of one topic from the publication sequence numbers of its messages."""

    def __init__(self) -> None:
        self._last: list[int] = []
        self._unnumbered = 0
        self.written = 0

    def observe(self, sequence: int | None) -> None:
        """Count one written message that carried publication sequence number ``sequence``.

        ``None`` or 0 (rmw without sequence numbers) counts the message as published and written.
        """
        self.written += 1
        if not sequence:
            self._unnumbered += 1
            return
        last = self._last
        for i, value in enumerate(last):
            if value == sequence - 1:
                last[i] = sequence
                return
        if sequence == 1:
            last.append(1)
            return
        below = [i for i, value in enumerate(last) if value < sequence]
        if below:
            last[max(below, key=lambda i: last[i])] = sequence
        else:
            last.append(sequence)

    def result(self) -> TopicAudit:
        """The audit so far."""
        return TopicAudit(published=sum(self._last) + self._unnumbered, written=self.written,
                          writers=len(self._last))


def audit_sequences(sequences: dict[str, list[int]]) -> dict[str, TopicAudit]:
    """Audit per topic from the recorded sequence numbers, in recording order."""
    out = {}
    for topic, seqs in sequences.items():
        audit = SequenceAudit()
        for seq in seqs:
            audit.observe(seq)
        out[topic] = audit.result()
    return out
