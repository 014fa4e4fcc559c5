"""rosbag2 bags in MCAP storage: a crash-tolerant writer and a generic reader.

Layout written (the one ``ros2 bag record -s mcap`` writes, rosbag2 format
version 9)::

    BAG/                      the bag is this folder
      metadata.yaml           rosbag2_bagfile_information (topics, counts, times)
      BAG_0.mcap              profile "ros2"; schemas "ros2msg"; channels "cdr"

Messages are CDR bytes exactly as they came off the wire (``raw=True``
subscriptions), so nothing is re-serialised. Message definitions and type
hashes (RIHS01) come from the rosbags typestore of ROS 2 Jazzy.

Crash tolerance: the MCAP data goes into chunks; :meth:`BagWriter.flush`
closes the chunk in progress and writes it, followed by a provisional MCAP
footer (no summary section, end magic) that the next flush overwrites, and
rewrites ``metadata.yaml`` (atomically). After a SIGKILL the file is therefore
a complete MCAP file holding every message up to the last flush: rosbags'
AnyReader (which needs the end magic, then scans the data section) and
``mcap``'s readers open it. :meth:`BagWriter.close` writes the summary, the
rosbag2 metadata record and the final ``metadata.yaml``.

Timestamps: ``log_time`` is the receive time of the recorder (wall clock,
ns since the epoch, like ``ros2 bag record`` without ``--use-sim-time``),
``publish_time`` the source time stamp where known, else the log time. Simulated time is
in the messages (``/clock``, header stamps).

No rclpy import: the analysis reads bags offline with this module.
"""
from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.opcode import Opcode
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

ROSBAG2_VERSION = 9
DEFAULT_CHUNK_SIZE = 256 * 1024        # bytes; flush() also closes chunks on a timer


class BagError(ValueError):
    """Not a bag that can be read; the message names the path and why."""


def jazzy_typestore() -> Typestore:
    """The message definitions of ROS 2 Jazzy (std, geometry, nav, sensor, ... msgs)."""
    return get_typestore(Stores.ROS2_JAZZY)


def qos_profile(reliable: bool = True, transient_local: bool = False, depth: int = 10) -> Qos:
    """A rosbags Qos record (for ``offered_qos_profiles``) from the three policies we use."""
    infinite = QosTime(9223372036, 854775807)     # how rosbag2 writes "no deadline"
    return Qos(QosHistory.KEEP_LAST, depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               infinite, infinite, QosLiveliness.AUTOMATIC, infinite, False)


# Footer record with summary_start = summary_offset_start = 0, crc 0, then the end magic.
_TRAILER = struct.pack("<BQQQI", Opcode.FOOTER, 20, 0, 0, 0) + MCAP0_MAGIC


class _TrailedFile:
    """Binary output for the MCAP writer that is a valid MCAP file after every commit.

    Writes are buffered; :meth:`commit` writes the buffered bytes at the end of
    the committed data in one ``pwrite`` together with :data:`_TRAILER`, which
    the next commit overwrites. ``tell`` is the logical position the MCAP
    writer uses for its indexes (the trailer is not part of it).
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._committed = 0
        self._pending = bytearray()

    def write(self, data: bytes | memoryview) -> int:
        self._pending += data
        return len(data)

    @property
    def pending(self) -> int:
        """Bytes written by the MCAP writer and not committed yet."""
        return len(self._pending)

    def tell(self) -> int:
        return self._committed + len(self._pending)

    def flush(self) -> None:
        """Called by the MCAP writer's flush(); committing is explicit."""

    def commit(self, trailer: bool = True) -> None:
        data = bytes(self._pending) + (_TRAILER if trailer else b"")
        view = memoryview(data)
        offset = self._committed
        while view:
            written = os.pwrite(self._fd, view, offset)
            view, offset = view[written:], offset + written
        self._committed += len(self._pending)
        self._pending.clear()

    def close(self) -> None:
        self.commit(trailer=False)
        os.ftruncate(self._fd, self._committed)
        os.fsync(self._fd)
        os.close(self._fd)


@dataclass
class _Topic:
    name: str
    msgtype: str
    channel_id: int
    qos: list[Qos]
    rihs01: str
    count: int = 0


class BagWriter:
    """Write a rosbag2 (v9) bag with MCAP storage.

    ``add_topic`` before writing a topic's messages; ``write`` CDR bytes;
    ``flush`` regularly (the recorder does, every second); ``close`` at the end.
    """

    def __init__(self, path: str | Path, typestore: Typestore | None = None,
                 chunk_size: int = DEFAULT_CHUNK_SIZE) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already; a bag is never overwritten")
        self.path.mkdir(parents=True)
        self.typestore = typestore or jazzy_typestore()
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self._stream = _TrailedFile(self.mcap_path)
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.NONE)
        self._writer.start(profile="ros2", library="usm_msgs_py.bag (mcap)")
        self._stream.commit()
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._start = 2**63 - 1
        self._end = 0
        self.closed = False
        self._write_metadata()

    # -- topics ---------------------------------------------------------------
    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        """Register ``topic`` of type ``msgtype`` ("pkg/msg/Type").

        Raises KeyError when the typestore does not know the type.
        """
        if topic in self._topics:
            raise ValueError(f"{topic}: added twice")
        if msgtype not in self.typestore.fielddefs:
            raise KeyError(f"{msgtype}: no message definition in the typestore")
        rihs01 = self.typestore.hash_rihs01(msgtype)
        if msgtype not in self._schemas:
            msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding="ros2msg", data=msgdef.encode())
        qos = list(qos)
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[msgtype],
            metadata={"offered_qos_profiles": _yaml_text(dump_qos_v9(qos)) if qos else "",
                      "topic_type_hash": rihs01})
        self._topics[topic] = _Topic(topic, msgtype, channel_id, qos, rihs01)
        # a crashed bag must still list its topics; flushing first keeps every
        # count in metadata.yaml on disk
        self.flush()

    # -- messages -----------------------------------------------------------------
    def write(self, topic: str, log_time: int, data: bytes | memoryview,
              publish_time: int | None = None) -> None:
        """Append one CDR-serialised message of ``topic`` received at ``log_time`` (ns)."""
        entry = self._topics[topic]
        self._writer.add_message(channel_id=entry.channel_id, log_time=int(log_time),
                                 data=bytes(data),
                                 publish_time=int(log_time if publish_time is None else publish_time),
                                 sequence=entry.count)
        entry.count += 1
        if self._stream.pending:          # the writer just closed a full chunk: on disk now
            self._stream.commit()
        self._start = min(self._start, int(log_time))
        self._end = max(self._end, int(log_time))

    def flush(self) -> None:
        """Close the chunk in progress, hand the bytes to the OS, refresh metadata.yaml.

        After this, a SIGKILL loses nothing written so far. The counts in
        metadata.yaml are those of the last flush, so every message they
        count is on disk.
        """
        if self.closed:
            return
        self._writer.flush()
        self._stream.commit()
        self._write_metadata()

    def close(self) -> None:
        """Finalise: MCAP summary and footer, rosbag2 metadata record, metadata.yaml."""
        if self.closed:
            return
        info = self._information()
        self._writer.add_metadata("rosbag2", {"serialized_metadata": _yaml_text(info)})
        self._writer.finish()
        self._stream.close()
        self.closed = True
        self._write_metadata()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self._topics.values())

    def topic_counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {name: t.count for name, t in self._topics.items()}

    # -- metadata.yaml ------------------------------------------------------------------
    def _information(self) -> dict[str, Any]:
        count = self.message_count
        start = self._start if count else 0
        duration = max(0, self._end - start) if count else 0
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.msgtype,
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": dump_qos_v9(t.qos),
                                    "type_description_hash": t.rihs01},
                 "message_count": t.count}
                for t in self._topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_path.name],
            "files": [{"path": self.mcap_path.name,
                       "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration},
                       "message_count": count}],
            "custom_data": {},
            "ros_distro": "jazzy",
        }

    def _write_metadata(self) -> None:
        text = _yaml_text({"rosbag2_bagfile_information": self._information()})
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(text + "\n")
        tmp.replace(self.path / "metadata.yaml")


def _yaml_text(data: Any) -> str:
    """Block-style YAML through libyaml (the recorder rewrites metadata.yaml at
    every flush: a pure-Python emitter cost a fifth of its CPU time)."""
    return yaml.dump(data, Dumper=yaml.CSafeDumper, default_flow_style=False,
                     sort_keys=False).strip()


# -- reading ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class BagMessage:
    topic: str
    msgtype: str
    log_time: int          # ns, as stored in the bag
    raw: bytes             # CDR
    msg: Any               # deserialised (rosbags dataclass)


@dataclass(frozen=True)
class BagTopic:
    name: str
    msgtype: str
    qos: list[Qos]          # offered_qos_profiles recorded with the topic
    count: int


@contextmanager
def _open(path: str | Path) -> Iterator[AnyReader]:
    """An open AnyReader with the Jazzy typestore, closed on exit; or :class:`BagError`."""
    try:
        reader = AnyReader([Path(path)], default_typestore=jazzy_typestore())
        reader.open()
    except (OSError, AnyReaderError) as exc:
        raise BagError(f"{path}: not a readable rosbag2 bag: {exc}") from None
    try:
        yield reader
    finally:
        reader.close()


def bag_info(path: str | Path) -> list[BagTopic]:
    """The topics of any rosbag2 bag with type, recorded QoS and message count."""
    with _open(path) as reader:
        return [BagTopic(c.topic, c.msgtype, list(getattr(c.ext, "offered_qos_profiles", [])),
                         c.msgcount) for c in reader.connections]


def read_raw(path: str | Path, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, type, log_time ns, CDR bytes) of every message of ``topics``, in time order."""
    wanted = None if topics is None else set(topics)
    with _open(path) as reader:
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        for connection, timestamp, raw in reader.messages(connections=connections):
            yield connection.topic, connection.msgtype, timestamp, bytes(raw)


def read_bag(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Every message of ``topics`` (all when None) of any rosbag2 bag, in time order.

    Uses rosbags' AnyReader with the Jazzy typestore; definitions stored in the
    bag take precedence, so bags from other tools and distros read as well.
    Raises :class:`BagError` when ``path`` is not a bag rosbags can open.
    """
    wanted = None if topics is None else set(topics)
    with _open(path) as reader:
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        for connection, timestamp, raw in reader.messages(connections=connections):
            yield BagMessage(connection.topic, connection.msgtype, timestamp, bytes(raw),
                             reader.deserialize(raw, connection.msgtype))


