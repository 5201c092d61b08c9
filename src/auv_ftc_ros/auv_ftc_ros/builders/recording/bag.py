"""rosbag2 files (``metadata.yaml`` + MCAP, the Jazzy default) written with ``rosbags`` and read
back with ``mcap``'s stream reader, which also reads a bag whose writer was killed: every chunk
written completely before the kill is returned and the bag is reported as truncated.

No rclpy here: the recorder node hands raw CDR bytes in, the analysis gets raw bytes out.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import yaml

from auv_msgs_py.contract import DATA_QOS, QosSpec


@cache
def jazzy_typestore() -> Any:
    """Rosbags' ROS 2 Jazzy type store (message definitions, CDR), built once per process."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


class BagWriter:
    """A rosbag2 (version 9, MCAP) writer; connections are added on first use.

    Args:
        path: bag directory to create (must not exist).

    """

    def __init__(self, path: Path | str) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.path = Path(path)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._typestore = jazzy_typestore()
        self._writer.open()
        self._conns: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[QosSpec] = (DATA_QOS,)) -> None:
        """Declare a topic (type hash from the Jazzy typestore, offered QoS recorded)."""
        if topic in self._conns:
            return
        from rosbags.interfaces import (
            Qos,
            QosDurability,
            QosHistory,
            QosLiveliness,
            QosReliability,
            QosTime,
        )

        never = QosTime(0x7FFFFFFF, 0xFFFFFFFF)
        profiles = [
            Qos(
                QosHistory.KEEP_LAST,
                q.depth,
                QosReliability.RELIABLE if q.reliable else QosReliability.BEST_EFFORT,
                QosDurability.TRANSIENT_LOCAL if q.transient_local else QosDurability.VOLATILE,
                never,
                never,
                QosLiveliness.AUTOMATIC,
                never,
                False,
            )
            for q in qos
        ]
        self._conns[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self._typestore, offered_qos_profiles=profiles
        )
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Append one serialized message (``topic`` must have been added)."""
        self._writer.write(self._conns[topic], stamp_ns, data)
        self.counts[topic] += 1

    def close(self, custom_data: dict[str, str] | None = None) -> None:
        """Finish the bag: last chunk, summary, ``metadata.yaml``."""
        if self.closed:
            return
        for k, v in (custom_data or {}).items():
            self._writer.set_custom_data(k, v)
        self._writer.close()
        self.closed = True


@dataclass
class BagContents:
    """Raw messages of a bag by topic, in file order, and how complete it was."""

    path: Path
    types: dict[str, str] = field(default_factory=dict)
    raw: dict[str, list[bytes]] = field(default_factory=dict)
    log_times: dict[str, list[int]] = field(default_factory=dict)
    truncated: bool = False
    note: str = ""
    custom_data: dict[str, str] = field(default_factory=dict)

    def messages(self, topic: str) -> list[bytes]:
        """Raw messages of ``topic`` (empty if none)."""
        return self.raw.get(topic, [])


def read_bag(path: Path | str) -> BagContents:
    """Read every complete record of the bag's MCAP file(s).

    A bag without ``metadata.yaml`` or whose MCAP file ends early (the writer was killed) is
    read up to its last complete chunk and marked ``truncated``, with a note saying so.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    path = Path(path)
    out = BagContents(path)
    meta_path = path / "metadata.yaml"
    files: Iterable[Path]
    if meta_path.is_file():
        meta = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
        files = [path / f for f in meta["relative_file_paths"]]
        out.custom_data = {str(k): str(v) for k, v in (meta.get("custom_data") or {}).items()}
    else:
        files = sorted(path.glob("*.mcap"))
        out.truncated = True
        out.note = "no metadata.yaml: the recorder did not close the bag"
        if not files:
            raise FileNotFoundError(f"{path}: no metadata.yaml and no .mcap file")
    for f in files:
        channels: dict[int, str] = {}
        by_id: dict[int, str] = {}  # schema id -> type name
        with f.open("rb") as fh:
            try:
                for rec in StreamReader(fh, skip_magic=False).records:
                    if isinstance(rec, Schema):
                        by_id[rec.id] = rec.name
                        continue
                    if isinstance(rec, Channel):
                        channels[rec.id] = rec.topic
                        out.types[rec.topic] = by_id.get(rec.schema_id, "")
                        out.raw.setdefault(rec.topic, [])
                        out.log_times.setdefault(rec.topic, [])
                    elif isinstance(rec, Message):
                        topic = channels[rec.channel_id]
                        out.raw[topic].append(bytes(rec.data))
                        out.log_times[topic].append(rec.log_time)
            except (McapError, EOFError, ValueError, KeyError) as exc:
                out.truncated = True
                out.note = (out.note + "; " if out.note else "") + (
                    f"{f.name} ends early ({type(exc).__name__}): "
                    "read up to the last complete chunk"
                )
    return out
