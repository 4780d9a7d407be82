"""Reading a recording back without a viewer: which entities it holds, its text logs, its attempts.

rerun 0.41 reads ``.rrd`` files with ``rerun.chunk.RrdReader`` (``rerun.dataframe`` is gone, and
``ChunkStore.reader()`` needs datafusion); a file that was never closed has no footer and is read by a full
scan (rerun warns; the warning is silenced here). Entity paths come back with a leading ``/``.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError


@dataclass
class EntityInfo:
    """What a recording holds at one entity path: rows, timelines, component columns, whether static."""

    rows: int = 0
    timelines: set[str] = field(default_factory=set)
    columns: set[str] = field(default_factory=set)
    static: bool = False


@dataclass
class RecordingContents:
    """The entities of a recording, its text log lines by entity, and its number of blueprints."""

    path: Path
    entities: dict[str, EntityInfo]
    texts: dict[str, list[str]]
    blueprints: int

    def under(self, prefix: str) -> list[str]:
        """Entity paths below ``prefix`` (with or without the leading ``/``), sorted."""
        root = "/" + prefix.strip("/")
        return sorted(p for p in self.entities if p == root or p.startswith(root + "/"))

    def children(self, prefix: str) -> list[str]:
        """Names of the direct children of ``prefix`` that have data somewhere below them."""
        root = "/" + prefix.strip("/") + "/"
        return sorted({p[len(root) :].split("/", 1)[0] for p in self.entities if p.startswith(root)})


def _reader(path: Path):
    from rerun.chunk import RrdReader

    if path.is_dir():
        raise InputError(f"{str(path)!r} is a folder, not a recording; give the .rrd file")
    if not path.is_file():
        raise InputError(f"no recording at {str(path)!r}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer": a recording of a run that did not close
        try:
            return RrdReader(str(path))
        except Exception as error:  # the bindings raise plain exceptions on a corrupt file
            raise InputError(f"{str(path)!r} is not a readable rerun recording: {error}") from None


def _chunks(reader, path: Path) -> list:
    """Every chunk of the recording; a damaged or truncated file is one clear error."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return list(reader.stream().to_chunks())
        except Exception as error:  # the bindings raise RuntimeError on a frame cut short
            raise InputError(
                f"recording {str(path)!r} is damaged or truncated (a run killed before it closed, or a partial "
                f"copy): {str(error).removeprefix(f'Failed to read RRD file at {path}: ')}"
            ) from None


def read_recording(path: str | Path) -> RecordingContents:
    """Scan a recording: every entity's rows, timelines and columns, and every ``TextLog`` / ``TextDocument`` text."""
    path = Path(path)
    reader = _reader(path)
    entities: dict[str, EntityInfo] = defaultdict(EntityInfo)
    texts: dict[str, list[tuple[int, str]]] = defaultdict(list)
    chunks = _chunks(reader, path)
    for order, chunk in enumerate(chunks):
        info = entities[chunk.entity_path]
        info.rows += chunk.num_rows
        info.timelines |= set(chunk.timeline_names)
        info.static |= bool(chunk.is_static)
        batch = chunk.to_record_batch()
        info.columns |= {name for name in batch.column_names if ":" in name}
        for column in ("TextLog:text", "TextDocument:text"):
            if column in batch.column_names:
                for k, cell in enumerate(batch.column(column).to_pylist()):
                    for text in cell or ():
                        texts[chunk.entity_path].append((order * 1_000_000 + k, text))
    ordered = {key: [text for _, text in sorted(values)] for key, values in texts.items()}
    return RecordingContents(path, dict(entities), ordered, len(reader.blueprints()))


def column_values(
    path: str | Path, entity: str, column: str, *, timeline: str | None = None
) -> list[tuple[object, object]]:
    """Every value of ``column`` (e.g. ``"Transform3D:translation"``) logged at ``entity``, in file order.

    Returns (time, value) pairs: the row's time on ``timeline`` (None for static rows or without a timeline;
    a ``timedelta`` for duration timelines such as ``sim_time``) and the cell as Python lists.
    """
    target = "/" + entity.strip("/")
    reader = _reader(Path(path))
    out: list[tuple[object, object]] = []
    chunks = [c for c in _chunks(reader, Path(path)) if c.entity_path == target]
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if column not in batch.column_names:
            continue
        values = batch.column(column).to_pylist()
        if timeline is not None and timeline in batch.column_names:
            times = batch.column(timeline).to_pylist()
        else:
            times = [None] * len(values)
        out.extend(zip(times, values, strict=True))
    return out


def summary_lines(contents: RecordingContents) -> list[str]:
    """A short human summary: parts, fitted SQs, ranking head, attempts with outcomes."""
    parts = contents.children("world/parts")
    fitted = [p for p in parts if f"/world/parts/{p}/sq" in contents.entities]
    lines = [
        f"{contents.path}: {len(contents.entities)} entities, {contents.blueprints} blueprint(s)",
        f"parts: {', '.join(parts) or '-'}; fitted SQs: {', '.join(fitted) or '-'}; "
        f"reference components: {', '.join(contents.children('reference/components')) or '-'}",
    ]
    table = contents.texts.get("/ranking/table", [])
    if table:
        rows = [
            line for line in table[-1].splitlines() if line.startswith("| 1 |") or line.startswith("| 2 |")
        ]
        lines += ["ranking:"] + [f"  {row}" for row in rows]
    outcomes = [t for t in contents.texts.get("/log/attempts", []) if "SUCCESS" in t or "FAILED" in t]
    lines += ["attempts:"] + [f"  {t}" for t in outcomes] if outcomes else ["no attempts recorded"]
    run = contents.texts.get("/log/run", [])
    lines += ["run log:"] + [f"  {t}" for t in run] if run else []
    return lines
