"""
A bag's messages in replay order (publish time, then recording order), read chunk by chunk.

A player publishes a bag's messages in the order of their publish times (their stamps),
which is not the log-time order the bag is read in: a road chunk is stamped ahead of the
clock it was recorded at, an event behind it. Sorting every message first keeps all of them
in memory. :class:`ReplayQueue` reads the bag twice instead: a first pass notes the
smallest publish time of each block of :data:`BLOCK` messages (in log-time order); the
second, while replaying, holds a heap of messages read but not yet published, and
publishes the smallest as soon as no message still unread can come before it (every block
after those read starts no earlier than the smallest publish time among them). The order
is exactly that of sorting ``(publish time, index in log order)``; memory holds the
block minima (8 bytes per block) and the messages read ahead of their turn.
"""

from __future__ import annotations

import heapq
from typing import Callable, Iterable, Iterator

import numpy as np
from suspension_msgs_py.bag.reader import BagReader

#: Messages a block of the first pass covers.
BLOCK = 1024


class ReplayQueue:
    """
    The messages of ``topics`` of a bag as ``(publish time ns, index, topic, data)``.

    Parameters
    ----------
    reader : BagReader
        The bag.
    topics : iterable of str
        The topics replayed.
    convert : callable
        ``convert(topic, data) -> data``: the bytes published (called on each message in
        the first pass too, so that a message it refuses raises at construction).

    Attributes
    ----------
    count : int
        Messages in the replay.

    """

    def __init__(self, reader: BagReader, topics: Iterable[str],
                 convert: Callable[[str, bytes], bytes]) -> None:
        self.topics = list(topics)
        self.reader = reader
        self.convert = convert
        minima: list[int] = []
        count = 0
        for message in reader.messages(self.topics):
            convert(message.topic, message.data)
            if count % BLOCK == 0:
                minima.append(message.publish_time_ns)
            elif message.publish_time_ns < minima[-1]:
                minima[-1] = message.publish_time_ns
            count += 1
        self.count = count
        # later[b]: the smallest publish time of blocks b, b + 1, ... (none: no bound).
        suffix = np.minimum.accumulate(np.array(minima[::-1], dtype=np.int64))[::-1]
        self._later = [int(v) for v in suffix] + [None]
        self._messages: Iterator | None = None
        self._heap: list[tuple[int, int, str, bytes]] = []
        self._read = 0
        self.first_ns = self.peek()[0] if count else 0

    def __len__(self) -> int:
        return self.count

    def _unread_bound(self) -> int | None:
        return self._later[self._read // BLOCK] if self._read < self.count else None

    def peek(self) -> tuple[int, int, str, bytes] | None:
        """Return the next message to publish (without taking it); None after the last."""
        if self._messages is None:
            self._messages = iter(self.reader.messages(self.topics))
        while self._read < self.count:
            bound = self._unread_bound()
            if self._heap and self._heap[0][0] <= bound:
                break
            for message in self._messages:
                heapq.heappush(self._heap, (message.publish_time_ns, self._read, message.topic,
                                            self.convert(message.topic, message.data)))
                self._read += 1
                if self._read % BLOCK == 0:
                    break
        return self._heap[0] if self._heap else None

    def pop(self) -> tuple[int, int, str, bytes]:
        """Take the next message to publish (IndexError after the last)."""
        if self.peek() is None:
            raise IndexError('the replay is over')
        return heapq.heappop(self._heap)
