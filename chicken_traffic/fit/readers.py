"""Readers: CSV, Parquet and ``/chicken_game_info`` MCAP recordings into columns and observations."""

from __future__ import annotations

import codecs
import csv
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.fit.observations import _ALIASES, Observations, observations_from_columns, warn_unknown_columns
from chicken_traffic.fit.settings import _settings

GAME_INFO_TOPIC = "/chicken_game_info"


def read_observations(paths: str | Path | Sequence[str | Path], config: Mapping[str, Any] | None = None) -> Observations:
    """Read one or more files: ``.csv`` or ``.parquet`` (our columns or the SUMO runner's
    ``decisions.csv``), ``.mcap`` (``/chicken_game_info`` recordings; subject = file stem).

    Crossings of different files are always different crossings (with several files, each
    crossing is named ``file:crossing``); a subject may walk in several files. Columns the fit does
    not know are ignored with an :class:`~chicken_traffic.fit.observations.UnknownColumnsWarning`
    (all files have the same columns, so the first file's are the ones named).
    """
    paths = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
    if not paths:
        raise ChickenInputError("no data files given")
    merged: dict[str, list[Any]] = {}
    for path in paths:
        columns = _read_columns(path, config)
        if merged and set(columns) != set(merged):
            raise ChickenInputError(f"{path} has columns {sorted(columns)}, unlike the files before it ({sorted(merged)})")
        if not merged:
            warn_unknown_columns(str(path), columns)
        crossing = next((name for name in _ALIASES["crossing"] if name in columns), None)
        if len(paths) > 1 and crossing is not None:
            columns[crossing] = [f"{path}:{value}" for value in columns[crossing]]
        for name, values in columns.items():
            merged.setdefault(name, []).extend(values)
    return observations_from_columns(merged, config)


def _read_columns(path: Path, config: Mapping[str, Any] | None) -> dict[str, list[Any]]:
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return read_csv_columns(path)
    if suffix == ".parquet":
        return read_parquet_columns(path)
    if suffix == ".mcap":
        return read_game_info_columns(path, config)
    raise ChickenInputError(f"{path}: unknown data format {suffix or '(no suffix)'}; allowed: .csv, .parquet, .mcap")


def read_csv_columns(path: str | Path) -> dict[str, list[str]]:
    """A CSV file's columns by header name (values as text).

    The text is UTF-8, with or without a byte-order mark (spreadsheets write one), or UTF-16 with
    its byte-order mark (Excel's "Unicode text"); anything else is an error naming the first byte
    that is not UTF-8. A header naming a column twice is an error (which of the two is meant?).
    """
    reader = csv.reader(io.StringIO(_decoded_text(Path(path)), newline=""))
    try:
        return _columns(path, reader)
    except csv.Error as exc:
        raise ChickenInputError(f"{path}, line {reader.line_num}: not CSV ({exc})") from None


def _columns(path: str | Path, reader: Any) -> dict[str, list[str]]:
    header = next(reader, None)
    if not header:
        raise ChickenInputError(f"{path}: empty file, expected a header row")
    header = [name.strip() for name in header]
    seen: dict[str, int] = {}
    for position, name in enumerate(header, start=1):
        if name in seen:
            raise ChickenInputError(f"{path}: column {name!r} is in the header twice (fields {seen[name]} and {position}); "
                                    "each column must have one name of its own")
        seen[name] = position
    columns: dict[str, list[str]] = {name: [] for name in header}
    for line, row in enumerate(reader, start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise ChickenInputError(f"{path}, line {line}: {len(row)} fields, the header has {len(header)}")
        for name, value in zip(header, row):
            columns[name].append(value)
    return columns


def _decoded_text(path: Path) -> str:
    """The file's text: UTF-16 after its byte-order mark, else UTF-8 with any byte-order mark dropped."""
    data = path.read_bytes()
    encoding = "utf-16" if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)) else "utf-8-sig"
    if encoding != "utf-16" and 0 in data:  # no CSV text holds NUL: UTF-16 without its byte-order mark
        raise ChickenInputError(f"{path}: byte {data.index(0)} is a NUL byte, as in UTF-16 without a byte-order mark; "
                                "save the file as UTF-8")
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as exc:
        offset = exc.start + (len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0)  # utf-8-sig counts after its mark
        expected = "UTF-16 (the file starts with its byte-order mark)" if encoding == "utf-16" else "UTF-8"
        raise ChickenInputError(f"{path}: byte {offset} (0x{data[offset]:02x}) is not {expected}; "
                                "save the file as UTF-8 (Latin-1, Windows-1252 and other encodings are not read)") from None
    return text


def read_parquet_columns(path: str | Path) -> dict[str, list[Any]]:
    """A Parquet file's columns by name (needs pyarrow)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except pa.ArrowInvalid as exc:
        raise ChickenInputError(f"{path}: not a readable Parquet file ({exc})") from None
    return table.to_pydict()


class RecordingDamagedWarning(UserWarning):
    """A recording was read only in part (cut short, or with damaged chunks); the message says how much was lost."""


def read_game_info_columns(path: str | Path, config: Mapping[str, Any] | None = None) -> dict[str, list[Any]]:
    """Observation columns from the ``/chicken_game_info`` messages of one ``.mcap`` recording.

    ``pod2_msgs/msg/GameInfo``: player 1 is the vehicle, player 2 the pedestrian. One recording
    is one subject (the file stem). Time is the header stamp (the log time when the stamp is
    zero). A box count of -1 means no conflict (the project's ROS node writes that), a pose at
    exactly (0, 0, 0) no pedestrian position. A crossing ends where messages pause for more than
    ``crossing_gap_s`` or the pedestrian's box count rises more than 2 above its last known value
    (walked back to the start). ``game_played`` is the interesting flag; distances are box counts
    times the box sizes; the pedestrian's action is inferred from the motion of ``player2_pose``
    over the next decision period.

    The file is read as a stream, so a recording without its summary (a node killed with SIGKILL)
    or with damaged chunks gives every message still readable, and a :class:`RecordingDamagedWarning`
    says how much was lost. Needs the ``ros`` extra.
    """
    import warnings

    from mcap.records import Channel, Message, Schema
    from mcap_ros2.decoder import DecoderFactory

    from vehicle_io.recording import Recording, mcap_records

    settings = _settings(config)
    rows: list[tuple[float, bool, int, int, float, float]] = []
    found, factory = Recording(), DecoderFactory()
    schemas: dict[int, Schema] = {}
    decoders: dict[int, Any] = {}  # channel id -> decoder, for the game-info channels
    for record in mcap_records(path, found):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.topic == GAME_INFO_TOPIC:
            decoders[record.id] = factory.decoder_for(record.message_encoding, schemas.get(record.schema_id))
        elif isinstance(record, Message) and decoders.get(record.channel_id) is not None:
            try:
                info = decoders[record.channel_id](record.data)
                stamp = info.header.stamp.sec + info.header.stamp.nanosec * 1e-9
                position = info.player2_pose.position
                values = (bool(info.game_played), int(info.player1discrete), int(info.player2discrete))
            except AttributeError as exc:  # another message type on the topic
                raise ChickenInputError(f"{path}: {GAME_INFO_TOPIC} messages are not pod2_msgs/msg/GameInfo ({exc})") from None
            except Exception as exc:  # noqa: BLE001 -- mcap_ros2 raises many kinds for bytes that are not the schema's
                raise ChickenInputError(f"{path}: a {GAME_INFO_TOPIC} message does not decode ({type(exc).__name__}: {exc})") from None
            origin = position.x == position.y == position.z == 0.0
            rows.append((stamp or record.log_time * 1e-9, *values, math.nan if origin else float(position.x), math.nan if origin else float(position.y)))
    if found.truncated and not found.read_bytes:
        raise ChickenInputError(f"{path}: not a readable mcap recording of {GAME_INFO_TOPIC} (not an MCAP file, or cut short before its first record)")
    if not rows:
        raise ChickenInputError(f"{path}: no {GAME_INFO_TOPIC} messages{'; ' + found.lost if found.lost else ''}")
    if found.lost:
        warnings.warn(RecordingDamagedWarning(f"{path}: read {len(rows)} {GAME_INFO_TOPIC} message(s); {found.lost}"), stacklevel=2)
    rows.sort(key=lambda row: row[0])
    time, played, vehicle_boxes, pedestrian_boxes, x, y = (list(column) for column in zip(*rows))
    crossing, number, last_known = [], 0, None
    for index, boxes in enumerate(pedestrian_boxes):
        rose = boxes >= 0 and last_known is not None and boxes > last_known + 2
        if index and (time[index] - time[index - 1] > settings["crossing_gap_s"] or rose):
            number, last_known = number + 1, None
        last_known = boxes if boxes >= 0 else last_known
        crossing.append(number)
    return {
        "subject": [Path(path).stem] * len(time),
        "crossing": crossing,
        "time_s": time,
        "pedestrian_boxes": pedestrian_boxes,
        "vehicle_boxes": vehicle_boxes,
        "interesting": played,
        "pedestrian_x": x,
        "pedestrian_y": y,
    }
