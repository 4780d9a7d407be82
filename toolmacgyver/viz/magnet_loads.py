"""The magnets in a recording: each pair's weld load over ``sim_time`` (``metrics/magnets/<pair>`` [N], sent
in column batches) and the engage / refuse / break events (``log/magnets``)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from .attempts import TIMELINE as ATTEMPT_TIMELINE

#: Magnet load samples buffered before they are sent as columns (they are also sent at every checkpoint).
SERIES_FLUSH = 200


class MagnetLoads:
    """The load series of the magnet pairs of the followed scene.

    A pair's load is its peak since the last sample, logged while it is engaged and once more (0) when it
    lets go; samples are buffered and sent as one column batch per pair (:meth:`flush`).
    """

    def __init__(self, stream: rr.RecordingStream) -> None:
        self.stream = stream
        self.pairs: list[str] = []
        self._peak: np.ndarray = np.zeros(0)
        self._engaged_logged: set[int] = set()
        self._series: dict[int, list[tuple[float, int, float]]] = {}  # pair -> (sim_time, attempt, load)
        self._series_len = 0

    def follow(self, magnet_pairs) -> None:
        """Name the pairs of a scene (``B0-C0``) and log each series' name with its rated strength."""
        names = [f"{p.a.part}{p.a.index}-{p.b.part}{p.b.index}" for p in magnet_pairs]
        self.pairs, self._peak = names, np.zeros(len(names))
        for name, pair in zip(names, magnet_pairs, strict=True):
            self.stream.log(
                f"metrics/magnets/{name}",
                rr.SeriesLines(names=f"{name} (rated {pair.strength:g} N)"),
                static=True,
            )

    def observe(self, magnets, data) -> None:
        """Keep each pair's peak load of this step (``magnets``: the env's MagnetSystem, ``data``: MjData)."""
        if self.pairs:
            self._peak = np.maximum(self._peak, magnets.loads(data))

    def sample(self, magnets, now: float, attempt: int) -> None:
        """Buffer a sample at ``now`` [s] of every pair engaged or loaded since the last one (and of those that
        just let go), and restart the peaks; send the buffer when it is full."""
        if self.pairs:
            engaged = set(np.flatnonzero(magnets.engaged_mask() | (self._peak > 0)).tolist())
            for k in engaged | self._engaged_logged:
                self._series.setdefault(k, []).append((now, attempt, float(self._peak[k])))
                self._series_len += 1
            self._engaged_logged = engaged
            self._peak[:] = 0.0
            if self._series_len >= SERIES_FLUSH:
                self.flush()

    def flush(self) -> None:
        """Send the buffered magnet loads: one column batch per pair."""
        for k, samples in sorted(self._series.items()):
            now, attempt, load = zip(*samples, strict=True)
            self.stream.send_columns(
                f"metrics/magnets/{self.pairs[k]}",
                indexes=[
                    rr.TimeColumn("sim_time", duration=np.asarray(now)),
                    rr.TimeColumn(ATTEMPT_TIMELINE, sequence=np.asarray(attempt)),
                ],
                columns=rr.Scalars.columns(scalars=np.asarray(load)),
            )
        self._series, self._series_len = {}, 0


def log_magnet_event(stream: rr.RecordingStream, event, *, sim_time: float, attempt: int) -> None:
    """One magnet event (engaged, refused, broke) as a text log at ``sim_time`` [s] of ``attempt``."""
    stream.set_time("sim_time", duration=sim_time)
    stream.set_time(ATTEMPT_TIMELINE, sequence=attempt)
    parts = "-".join(event.parts)
    load = f", load {event.load:.2f} N" if event.load else ""
    level = rr.TextLogLevel.WARN if event.kind in ("broke", "refused") else rr.TextLogLevel.INFO
    stream.log("log/magnets", rr.TextLog(f"magnets {parts} {event.kind}{load}", level=level))
