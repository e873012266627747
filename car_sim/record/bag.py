"""Reading a bag's summary (``car-sim bag info``) and repairing a bag whose
recorder was killed (``car-sim bag repair``).

A killed recorder leaves an MCAP file without summary and footer and no
``metadata.yaml``.  Every chunk the recorder completed is on disk whole
(the writer hands complete chunks to the operating system), so repair reads
the file record by record, keeps every chunk that is complete and passes
its CRC, stops at the first record that is cut off or corrupt, and writes a
new file with those messages, a summary and ``metadata.yaml``.  The loss is
the chunk that was still being filled in memory (at most one chunk,
``chunk_size`` bytes of messages, and at most the recorder's
``flush_period_s`` of messages) plus whatever followed a corrupt record.
The damaged original is kept next to it as ``<name>.damaged`` unless asked
otherwise.
"""

from __future__ import annotations

import datetime
import io
import os
import struct

import yaml

from ..model.schema import ConfigError
from . import writer as bagwriter

_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")   # opcode, length


def _load_metadata(bag_dir: str) -> dict:
    path = os.path.join(bag_dir, bagwriter.METADATA_FILE)
    if not os.path.isdir(bag_dir):
        raise ConfigError("bag", "path", bag_dir, "a bag directory")
    if not os.path.isfile(path):
        raise ConfigError("bag", "path", bag_dir,
                          "a bag with metadata.yaml (after a crash: car-sim bag repair DIR)")
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
        return doc["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ConfigError("bag", "metadata.yaml", path, f"rosbag2 metadata ({exc})") from None


def _summary(path: str):
    """(chunk count, set of compressions, statistics) from the MCAP summary,
    or None when the file has no readable summary."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            s = make_reader(f).get_summary()
    except (OSError, McapError, ValueError, struct.error, KeyError, IndexError):
        return None   # UnicodeDecodeError is a ValueError
    if s is None:
        return None
    return len(s.chunk_indexes), {c.compression or "none" for c in s.chunk_indexes}, s.statistics


def bag_info(bag_dir: str) -> dict:
    """What ``ros2 bag info`` shows, from ``metadata.yaml`` (sizes and chunks
    from the files themselves).  Times in nanoseconds of the bag's clock
    (sim time for our recordings)."""
    bag_dir = os.path.abspath(bag_dir)
    md = _load_metadata(bag_dir)
    files, size, chunks, compressions, intact = [], 0, 0, set(), True
    for rel in md.get("relative_file_paths", []):
        p = os.path.join(bag_dir, rel)
        fsize = os.path.getsize(p) if os.path.isfile(p) else None
        s = _summary(p) if fsize is not None else None
        if s is None:
            intact = False
        else:
            chunks += s[0]
            compressions |= s[1]
        size += fsize or 0
        files.append({"path": rel, "size_bytes": fsize, "summary": s is not None})
    start = int(md["starting_time"]["nanoseconds_since_epoch"])
    duration = int(md["duration"]["nanoseconds"])
    topics = [{"name": t["topic_metadata"]["name"], "type": t["topic_metadata"]["type"],
               "count": int(t["message_count"]),
               "serialization_format": t["topic_metadata"]["serialization_format"]}
              for t in md.get("topics_with_message_count", [])]
    return {
        "path": bag_dir, "files": files, "size_bytes": size,
        "storage_identifier": md.get("storage_identifier", ""),
        "ros_distro": md.get("ros_distro", ""), "version": md.get("version"),
        "start_ns": start, "end_ns": start + duration, "duration_ns": duration,
        "message_count": int(md.get("message_count", 0)), "topics": topics,
        "chunks": chunks, "chunk_compression": sorted(compressions), "intact": intact,
    }


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024.0
    return f"{n} B"


def _when(ns: int) -> str:
    t = datetime.datetime.fromtimestamp(ns // 1_000_000_000, tz=datetime.timezone.utc)
    return f"{t:%b %e %Y %H:%M:%S}.{ns % 1_000_000_000:09d} UTC ({ns / 1e9:.9f})"


def format_info(info: dict) -> str:
    """The ``ros2 bag info`` layout (times in UTC; ours are sim time, from 0)."""
    w = 19
    lines = [
        f"{'Files:':<{w}}" + ", ".join(f["path"] for f in info["files"]),
        f"{'Bag size:':<{w}}{_size(info['size_bytes'])}",
        f"{'Storage id:':<{w}}{info['storage_identifier']}",
        f"{'ROS Distro:':<{w}}{info['ros_distro']}",
        f"{'Duration:':<{w}}{info['duration_ns'] / 1e9:.9f}s",
        f"{'Start:':<{w}}{_when(info['start_ns'])}",
        f"{'End:':<{w}}{_when(info['end_ns'])}",
        f"{'Messages:':<{w}}{info['message_count']}",
        f"{'Chunks:':<{w}}{info['chunks']} ({', '.join(info['chunk_compression']) or '-'})"
        + ("" if info["intact"] else "  [a file has no summary: car-sim bag repair]"),
    ]
    topics = info["topics"]
    name_w = max((len(t["name"]) for t in topics), default=0)
    type_w = max((len(t["type"]) for t in topics), default=0)
    for i, t in enumerate(topics):
        head = "Topic information: " if i == 0 else " " * w
        lines.append(f"{head}Topic: {t['name']:<{name_w}} | Type: {t['type']:<{type_w}} | "
                     f"Count: {t['count']} | Serialization Format: {t['serialization_format']}")
    if not topics:
        lines.append("Topic information: ")
    return "\n".join(lines)


# -- repair ---------------------------------------------------------------------

def scan(path: str):
    """Yield the usable records of a possibly truncated MCAP file in file
    order: ("chunk", compression) before the records of each chunk, then
    ("schema" | "channel" | "message", record).  The last item is ("end",
    dict): ``result`` complete (footer reached), truncated (a record cut
    off) or corrupt (a record that does not parse or fails its CRC), the
    complete chunks kept and the bytes dropped after the last usable
    record."""
    from mcap.data_stream import ReadDataStream
    from mcap.exceptions import McapError
    from mcap.opcode import Opcode
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import CRCValidationError, breakup_chunk

    kinds = {Schema: "schema", Channel: "channel", Message: "message"}
    size = os.path.getsize(path)
    chunks, result = 0, "truncated"
    with open(path, "rb") as f:
        if f.read(len(_MAGIC)) != _MAGIC:
            raise ConfigError("bag repair", "file", path, "an MCAP file (no MCAP magic)")
        good = f.tell()
        while True:
            head = f.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                break
            opcode, length = _RECORD_HEAD.unpack(head)
            if length > size - f.tell():
                break
            body = f.read(length)
            stream = ReadDataStream(io.BytesIO(body))
            items = []
            try:
                if opcode == Opcode.FOOTER:
                    good, result = f.tell(), "complete"
                    break
                if opcode == Opcode.CHUNK:
                    chunk = Chunk.read(stream)
                    records = breakup_chunk(chunk, validate_crc=True)
                    items = [("chunk", chunk.compression)]
                    items += [(kinds[type(r)], r) for r in records if type(r) in kinds]
                    chunks += 1
                elif opcode == Opcode.SCHEMA:
                    items = [("schema", Schema.read(stream))]
                elif opcode == Opcode.CHANNEL:
                    items = [("channel", Channel.read(stream))]
                elif opcode == Opcode.MESSAGE:
                    items = [("message", Message.read(stream, length))]
                # other records (header, indexes, metadata, summary) carry
                # nothing that is not rebuilt
            except (CRCValidationError, McapError, ValueError, struct.error, KeyError,
                    IndexError):
                result = "corrupt"
                break
            yield from items
            good = f.tell()
    yield ("end", {"result": result, "chunks": chunks, "dropped_bytes": size - good})


def _bag_files(bag_dir: str) -> list[str]:
    names = sorted(n for n in os.listdir(bag_dir)
                   if n.endswith(".mcap") and os.path.isfile(os.path.join(bag_dir, n)))
    if not names:
        raise ConfigError("bag repair", "path", bag_dir, "a bag directory with an .mcap file")
    return names


def _topic(topics: dict, channel, schema) -> dict:
    return topics.setdefault(channel.topic, {
        "name": channel.topic, "type": schema.name if schema is not None else "",
        "qos": bagwriter.load_qos(channel.metadata.get("offered_qos_profiles", "")),
        "type_hash": channel.metadata.get("topic_type_hash", ""), "count": 0})


def _read_intact(path: str, topics: dict):
    """Counts and times of a file with a valid summary, without rewriting it."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        s = make_reader(f).get_summary()
    st = s.statistics
    for cid, ch in s.channels.items():
        t = _topic(topics, ch, s.schemas.get(ch.schema_id))
        t["count"] += st.channel_message_counts.get(cid, 0)
    return {"count": st.message_count, "start_ns": st.message_start_time,
            "end_ns": st.message_end_time}, len(s.chunk_indexes)


def _rebuild(path: str, topics: dict, keep_damaged: bool):
    """Copy the usable records of ``path`` into a new file that replaces it."""
    from mcap.writer import CompressionType, Writer

    tmp = path + ".repairing"
    if os.path.exists(tmp):
        os.remove(tmp)
    out = bagwriter._DirectFile(tmp)
    writer = None
    schemas, channels, new_schema, new_channel = {}, {}, {}, {}
    count, start, stop, end = 0, None, None, None
    try:
        for kind, r in scan(path):
            if kind == "end":
                end = r
            elif kind == "chunk":
                if writer is None:   # keep the compression the recorder chose
                    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}.get(
                        r, CompressionType.NONE)
                    writer = Writer(out, compression=comp, enable_crcs=True)
                    writer.start(bagwriter.PROFILE, bagwriter.LIBRARY)
            elif kind == "schema":
                schemas[r.id] = r
            elif kind == "channel":
                channels[r.id] = r
                _topic(topics, r, schemas.get(r.schema_id))
            else:
                ch = channels.get(r.channel_id)
                if ch is None:
                    continue   # its channel record was lost with an earlier chunk
                if writer is None:
                    writer = Writer(out, compression=CompressionType.ZSTD, enable_crcs=True)
                    writer.start(bagwriter.PROFILE, bagwriter.LIBRARY)
                sc = schemas.get(ch.schema_id)
                if ch.schema_id not in new_schema and sc is not None:
                    new_schema[ch.schema_id] = writer.register_schema(sc.name, sc.encoding,
                                                                      sc.data)
                if ch.id not in new_channel:
                    new_channel[ch.id] = writer.register_channel(
                        ch.topic, ch.message_encoding, new_schema.get(ch.schema_id, 0),
                        dict(ch.metadata))
                writer.add_message(new_channel[ch.id], r.log_time, r.data, r.publish_time,
                                   r.sequence)
                _topic(topics, ch, sc)["count"] += 1
                count += 1
                start = r.log_time if start is None else min(start, r.log_time)
                stop = r.log_time if stop is None else max(stop, r.log_time)
        if writer is None:
            writer = Writer(out, compression=CompressionType.ZSTD, enable_crcs=True)
            writer.start(bagwriter.PROFILE, bagwriter.LIBRARY)
        writer.finish()
    finally:
        out.close()
    if keep_damaged:
        os.replace(path, path + ".damaged")
    os.replace(tmp, path)
    return {"count": count, "start_ns": start or 0, "end_ns": stop or 0}, end


def repair(bag_dir: str, keep_damaged: bool = True) -> dict:
    """Make ``bag_dir`` a valid bag again: every ``.mcap`` file without a
    valid summary is rebuilt from its complete chunks (the original kept
    as ``<name>.damaged`` if ``keep_damaged``), and ``metadata.yaml`` is
    written from what the files hold.  Returns per-file figures."""
    bag_dir = os.path.abspath(bag_dir)
    if not os.path.isdir(bag_dir):
        raise ConfigError("bag repair", "path", bag_dir, "a bag directory")
    try:
        distro = _load_metadata(bag_dir).get("ros_distro")
    except ConfigError:
        distro = None       # no (or no readable) metadata.yaml: the usual case
    topics: dict[str, dict] = {}
    files, report = [], []
    for name in _bag_files(bag_dir):
        path = os.path.join(bag_dir, name)
        if _summary(path) is not None:
            span, chunks = _read_intact(path, topics)
            end = {"result": "complete", "chunks": chunks, "dropped_bytes": 0}
            rebuilt = False
        else:
            span, end = _rebuild(path, topics, keep_damaged)
            rebuilt = True
        files.append({"path": name, **span})
        report.append({"path": name, "result": end["result"], "rebuilt": rebuilt,
                       "complete_chunks": end["chunks"], "messages": span["count"],
                       "dropped_bytes": end["dropped_bytes"],
                       "damaged_copy": name + ".damaged" if rebuilt and keep_damaged else None})
    info = bagwriter.bag_metadata(files, list(topics.values()),
                                  distro or bagwriter.default_distro())
    bagwriter.write_metadata(bag_dir, info)
    return {"path": bag_dir, "files": report, "message_count": info["message_count"],
            "topics": {t["name"]: t["count"] for t in topics.values()}}


def format_repair(result: dict) -> str:
    lines = []
    for f in result["files"]:
        if not f["rebuilt"]:
            lines.append(f"{f['path']}: intact ({f['complete_chunks']} chunks, "
                         f"{f['messages']} messages); metadata.yaml rewritten")
            continue
        lines.append(f"{f['path']}: {f['result']}; kept {f['complete_chunks']} complete chunks, "
                     f"{f['messages']} messages; dropped the last {f['dropped_bytes']} bytes")
        if f["damaged_copy"]:
            lines.append(f"  original kept as {f['damaged_copy']}")
    lines.append(f"metadata.yaml: {result['message_count']} messages on "
                 f"{len(result['topics'])} topics")
    return "\n".join(lines)
