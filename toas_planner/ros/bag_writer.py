"""A rosbag2-compatible bag directory with one MCAP file, written without rosbag2.

The layout is what rosbag2 (Jazzy, metadata version 9) records with the
``mcap`` storage plugin, so ``ros2 bag info/play``, rosbags, Foxglove and
the project's :mod:`toas_planner.bags.reader` all open it:

- ``<dir>/<dir name>_0.mcap``: profile ``ros2``; per type one schema with
  encoding ``ros2msg`` carrying the complete definition
  (:func:`~toas_planner.bags.message_definitions.message_definition_text`);
  per topic one channel with message encoding ``cdr`` and metadata
  ``offered_qos_profiles`` (YAML text) and ``topic_type_hash`` (RIHS01);
  messages serialised by rclpy; at close a ``rosbag2`` metadata record with
  the serialised bag metadata, as rosbag2's storage plugin writes it.
- ``<dir>/metadata.yaml``: ``rosbag2_bagfile_information`` with the version
  9 keys (:mod:`toas_planner.bags.metadata`), written when the bag is
  closed. Its presence marks a closed bag (the demo and the tests wait for
  it). If it cannot be written then (the directory was made read-only),
  the MCAP is still complete and ``toas bag reindex DIR`` rebuilds it.

Closing on signals: :meth:`BagWriter.request_close` only sets a flag, so it
may be called from a signal handler; the main thread sees
:attr:`BagWriter.close_requested` and calls :meth:`BagWriter.close`. Closing
from inside a signal handler could deadlock on the writer's lock or cut a
record in half, so the writer never does that itself.
"""

import atexit
import contextlib
import os
import queue
import signal
import threading
import weakref
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType, TracebackType
from typing import IO, Any, Literal

from mcap.writer import CompressionType, Writer
from rosidl_parser import definition as rd

from toas_planner.runtime.dds_env import apply_loopback_env
from toas_planner.bags.metadata import (METADATA_FILENAME, METADATA_VERSION,  # noqa: F401
                                        MESSAGE_ENCODING, ROS_DISTRO, bag_information,
                                        dump_yaml, topic_entry, write_metadata)
from toas_planner.bags.message_definitions import (SCHEMA_ENCODING, message_class,
                                                   message_definition_text, normalize_type_name,
                                                   type_description_hash, type_name_of)

# rclpy may be imported first here (nodes import this module early), so the
# loopback-only DDS settings have to be in place before it loads.
apply_loopback_env()
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

#: MCAP profile of ROS 2 bags.
MCAP_PROFILE = "ros2"

_LIBRARY = "toas_planner.ros.bag_writer"


@dataclass(frozen=True)
class TopicRecord:
    """One topic of a bag, as it appears in ``metadata.yaml``.

    Attributes
    ----------
    name : str
        Fully qualified topic name, e.g. ``/joint_states``.
    type_name : str
        ``pkg/msg/Type``.
    offered_qos_profiles : tuple of dict
        rosbag2 version-9 QoS dictionaries (see :func:`qos_profile_to_dict`).
    type_description_hash : str
        ``RIHS01_...`` or empty.
    """

    name: str
    type_name: str
    offered_qos_profiles: tuple[dict[str, Any], ...]
    type_description_hash: str


#: What the writer thread is handed, in call order.
_QueueItem = (tuple[Literal["message"], str, bytes, int, int]
              | tuple[Literal["topic"], TopicRecord, str] | tuple[Literal["close"]])
#: A topic's QoS as :meth:`BagWriter.add_topic` takes it.
QosArgument = (QoSProfile | Mapping[str, Any] | Sequence[QoSProfile | Mapping[str, Any]]
               | None)


def _duration_dict(duration: Duration) -> dict[str, int]:
    ns = int(duration.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_profile_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """Return an rclpy QoS profile as rosbag2 (metadata version 9) writes it.

    Parameters
    ----------
    qos : rclpy.qos.QoSProfile
        The profile.

    Returns
    -------
    dict
        Keys ``history, depth, reliability, durability, deadline, lifespan,
        liveliness, liveliness_lease_duration,
        avoid_ros_namespace_conventions``; policies as lower-case names
        (``keep_last``, ``reliable``, ``transient_local``, ...), times as
        ``{sec, nsec}``.
    """
    return {
        "history": qos.history.name.lower(),
        "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": _duration_dict(qos.deadline),
        "lifespan": _duration_dict(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


_QOS_KEYS = frozenset(("history", "depth", "reliability", "durability", "deadline", "lifespan",
                       "liveliness", "liveliness_lease_duration",
                       "avoid_ros_namespace_conventions"))


def _qos_dicts(qos: QosArgument) -> tuple[dict[str, Any], ...]:
    if qos is None:
        return ()
    profiles = qos if isinstance(qos, (list, tuple)) else [qos]
    out = []
    for i, profile in enumerate(profiles):
        if isinstance(profile, dict):  # already converted (e.g. sent by another process)
            if set(profile) != _QOS_KEYS:
                raise ValueError(f"qos[{i}] must have the keys {sorted(_QOS_KEYS)}, got "
                                 f"{sorted(profile)}")
            out.append(dict(profile))
            continue
        if not all(hasattr(profile, a) for a in ("history", "depth", "reliability")):
            raise ValueError(f"qos[{i}] must be an rclpy.qos.QoSProfile, got "
                             f"{type(profile).__name__}")
        out.append(qos_profile_to_dict(profile))
    return tuple(out)


_BASIC_SIZES = {
    "boolean": 1, "octet": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2,
    "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float": 4, "double": 8,
}


class _CdrLayout:
    """Length and padding positions of a message in plain (XCDR1) CDR.

    rmw_fastrtps' ``rmw_serialize`` (behind ``rclpy.serialization``) reports
    its size *estimate* as the buffer length, which can exceed the data by a
    few bytes (an empty ``float64[]`` is counted with its alignment), and it
    leaves padding bytes uninitialised. Strict readers (rosbags allows at most
    3 trailing bytes) reject such a payload, so the writer cuts it to the
    real length and zeroes the padding, computed here from the message's
    rosidl introspection. Offsets are relative to the payload start (after
    the 4-byte encapsulation header), as XCDR1 alignment is.
    """

    def __init__(self) -> None:
        self.offset = 0
        self.pads: list[tuple[int, int]] = []  # [start, stop) byte ranges

    def align(self, size: int) -> None:
        pad = (-self.offset) % min(size, 8)
        if pad:
            self.pads.append((self.offset, self.offset + pad))
            self.offset += pad

    def basic(self, size: int, count: int = 1) -> None:
        if count:
            self.align(size)
            self.offset += size * count

    def string(self, value: str) -> None:
        self.basic(4)
        self.offset += len(value.encode("utf-8")) + 1

    def value(self, slot_type: rd.AbstractType, value: Any) -> None:
        if isinstance(slot_type, rd.BasicType):
            self.basic(_BASIC_SIZES[slot_type.typename])
        elif isinstance(slot_type, rd.AbstractWString):
            raise _UnsupportedLayout()
        elif isinstance(slot_type, rd.AbstractString):
            self.string(value)
        elif isinstance(slot_type, rd.NamespacedType):
            self.message(value)
        elif isinstance(slot_type, (rd.Array, rd.AbstractSequence)):
            if isinstance(slot_type, rd.AbstractSequence):
                self.basic(4)
            inner = slot_type.value_type
            if isinstance(inner, rd.BasicType):
                self.basic(_BASIC_SIZES[inner.typename], len(value))
            else:
                for item in value:
                    self.value(inner, item)
        else:
            raise _UnsupportedLayout()

    def message(self, msg: Any) -> None:
        for name, slot_type in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES):
            self.value(slot_type, getattr(msg, name))


class _UnsupportedLayout(Exception):
    """A field type whose CDR layout :class:`_CdrLayout` does not model."""


def _exact_cdr(msg: Any) -> bytes:
    """Serialise ``msg`` with rclpy, cut to its real length, padding zeroed."""
    data = bytearray(serialize_message(msg))
    layout = _CdrLayout()
    try:
        layout.message(msg)
    except _UnsupportedLayout:
        return bytes(data)  # wstrings: keep rclpy's bytes unchanged
    end = 4 + layout.offset
    if end > len(data):  # never expected; keep what rclpy produced
        return bytes(data)
    for start, stop in layout.pads:
        data[4 + start:4 + stop] = bytes(stop - start)
    return bytes(data[:end])


def message_cdr(msg: Any) -> bytes:
    """Return the CDR bytes :meth:`BagWriter.write` stores for ``msg``.

    Parameters
    ----------
    msg : message
        A ROS message instance.

    Returns
    -------
    bytes
        rclpy's serialisation cut to its real length, padding zeroed.
    """
    return _exact_cdr(msg)


def _check_topic_name(name: object) -> None:
    if not isinstance(name, str) or not name.startswith("/") or len(name) < 2:
        raise ValueError(f"name must be a fully qualified topic name like '/joint_states', "
                         f"got {name!r}")
    if any(not (c.isalnum() or c in "_/~{}") for c in name) or "//" in name:
        raise ValueError(f"name {name!r} has characters not allowed in a ROS topic name")


def _check_time_ns(field: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{field} must be an int (ns), got {type(value).__name__}")
    if not 0 <= value < 1 << 64:
        raise ValueError(f"{field} must be in [0, 2**64) ns, got {value}")


class _MetadataNotWritten(Exception):
    """The MCAP was finished but ``metadata.yaml`` could not be written."""

    def __init__(self, path: Path, mcap_path: Path, cause: BaseException) -> None:
        if mcap_path.is_file():
            then = f"the MCAP is complete: `toas bag reindex {path}` rebuilds it"
        else:  # the directory (or the file) was removed: nothing to repair
            then = f"{mcap_path} no longer exists"
        super().__init__(f"metadata.yaml not written ({type(cause).__name__}: {cause}); {then}")


class BagWriter:
    """Write a rosbag2-compatible MCAP bag directory.

    Parameters
    ----------
    directory : str or os.PathLike
        Bag directory to create. It must not exist, or be an empty directory.
    storage_id : str
        Only ``"mcap"`` is supported.
    chunk_size : int
        MCAP chunk size in bytes (messages are buffered per chunk until it
        is full or the bag is closed).

    Notes
    -----
    Callers validate and serialise; a dedicated thread owns the MCAP file
    and writes in call order. So a node's 200 Hz streaming thread never
    waits for the disk, and an asynchronous ``KeyboardInterrupt`` (rclpy
    lets SIGINT raise one in the main thread) can never cut a record in
    half: the MCAP is only touched by a thread Python signals do not reach.
    Use as a context manager or call :meth:`close`; closing twice is
    harmless, and writers still open at interpreter exit are closed then.
    A process killed without a chance to close (SIGKILL, power loss) leaves
    an MCAP without its summary and no ``metadata.yaml``.
    """

    def __init__(self, directory: str | os.PathLike[str], storage_id: str = "mcap",
                 chunk_size: int = 256 * 1024) -> None:
        if storage_id != "mcap":
            raise ValueError(f"storage_id must be 'mcap', got {storage_id!r}")
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
            raise ValueError(f"chunk_size must be a positive int (bytes), got {chunk_size!r}")
        path = Path(directory)
        if not path.name:
            raise ValueError(f"directory {str(directory)!r} has no name")
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            raise ValueError(f"directory {str(path)!r} already exists and is not an empty "
                             "directory")
        path.mkdir(parents=True, exist_ok=True)
        self._path = path
        self._storage_id = storage_id
        self._mcap_name = f"{path.name}_0.mcap"
        self._close_requested = False
        self._closed = False
        self._closing = False
        self._error: BaseException | None = None
        # Caller side: validation state, guarded by _api_lock.
        self._api_lock = threading.Lock()
        self._classes: dict[str, type] = {}  # topic -> its message class
        # Writer-thread side: the file and the statistics of what is in it.
        self._stats_lock = threading.Lock()
        self._topics: dict[str, TopicRecord] = {}
        self._counts: dict[str, int] = {}
        self._message_count = 0
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        stream = open(path / self._mcap_name, "wb")
        writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.NONE)
        writer.start(profile=MCAP_PROFILE, library=_LIBRARY)
        self._queue: queue.SimpleQueue[_QueueItem] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, args=(stream, writer),
                                        name=f"bag_writer[{path.name}]", daemon=True)
        self._thread.start()
        _OPEN_WRITERS.add(self)

    # ------------------------------------------------------------------ state
    @property
    def path(self) -> Path:
        """pathlib.Path: the bag directory."""
        return self._path

    @property
    def mcap_path(self) -> Path:
        """pathlib.Path: the MCAP file inside the bag directory."""
        return self._path / self._mcap_name

    @property
    def closed(self) -> bool:
        """bool: whether :meth:`close` has completed."""
        return self._closed

    @property
    def closing(self) -> bool:
        """bool: whether :meth:`close` has begun (no message is taken after that)."""
        return self._closing

    @property
    def close_requested(self) -> bool:
        """bool: whether :meth:`request_close` was called (e.g. by a signal)."""
        return self._close_requested

    @property
    def message_count(self) -> int:
        """int: messages in the file so far (written by the writer thread)."""
        return self._message_count

    def topic_message_counts(self) -> dict[str, int]:
        """Return the number of messages in the file per topic.

        Returns
        -------
        dict
            Topic name -> count.
        """
        with self._stats_lock:
            return dict(self._counts)

    def topics(self) -> tuple[TopicRecord, ...]:
        """Return the topics in the file.

        Returns
        -------
        tuple of TopicRecord
            In the order they were added.
        """
        with self._stats_lock:
            return tuple(self._topics.values())

    # ------------------------------------------------------------------ caller side
    def _check_usable(self) -> None:
        if self._closing:
            raise ValueError(f"bag {str(self._path)!r} is closed")
        if self._error is not None:
            raise OSError(f"bag {str(self._path)!r}: writing failed: {self._error!r}")

    def add_topic(self, name: str, type_name: str, qos: QosArgument = None) -> None:
        """Add a topic (an MCAP channel, with its type's schema if new).

        Parameters
        ----------
        name : str
            Fully qualified topic name, e.g. ``/joint_commands``.
        type_name : str
            ``pkg/msg/Type`` (or ``pkg/Type``).
        qos : rclpy.qos.QoSProfile or sequence of them, optional
            The QoS the topic's publishers offer, stored as
            ``offered_qos_profiles`` (rosbag2 uses it on playback); a profile
            may also be given as the dict of :func:`qos_profile_to_dict`.

        Raises
        ------
        ValueError
            On a malformed or duplicate name, an unknown type or a bad QoS.
        """
        _check_topic_name(name)
        type_name = normalize_type_name(type_name)
        cls = message_class(type_name)
        qos_dicts = _qos_dicts(qos)
        text = message_definition_text(type_name)
        record = TopicRecord(name=name, type_name=type_name, offered_qos_profiles=qos_dicts,
                             type_description_hash=type_description_hash(type_name))
        with self._api_lock:
            self._check_usable()
            if name in self._classes:
                raise ValueError(f"name {name!r}: topic already added to the bag")
            self._classes[name] = cls
            self._queue.put(("topic", record, text))

    def write(self, topic: str, msg: Any, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Queue one message for writing (in call order).

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        msg : message or bytes
            An instance of the topic's message class, or its CDR
            serialisation (e.g. from a ``raw=True`` subscription).
        log_time_ns : int
            Receive/record time, ns since the epoch of the node clock (the
            bag's time axis; rosbag2's ``recv_timestamp``).
        publish_time_ns : int, optional
            Time the message was published (ns); ``log_time_ns`` when None.

        Raises
        ------
        ValueError
            On an unknown topic, a message of another type, bad times or a
            closed bag.
        OSError
            If the writer thread failed to write earlier messages.
        """
        _check_time_ns("log_time_ns", log_time_ns)
        if publish_time_ns is None:
            publish_time_ns = log_time_ns
        _check_time_ns("publish_time_ns", publish_time_ns)
        cls = self._classes.get(topic)
        if cls is None:
            raise ValueError(f"topic {topic!r} was not added to the bag (add_topic first)")
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data = bytes(msg)
        elif isinstance(msg, cls):
            data = _exact_cdr(msg)
        else:
            raise ValueError(f"msg for topic {topic!r} must be {type_name_of(cls)} or bytes, "
                             f"got {type(msg).__module__}.{type(msg).__name__}")
        with self._api_lock:
            self._check_usable()
            self._queue.put(("message", topic, data, log_time_ns, publish_time_ns))

    # ------------------------------------------------------------------ writer thread
    def _run(self, stream: IO[bytes], writer: Writer) -> None:
        schema_ids: dict[str, int] = {}
        channel_ids: dict[str, int] = {}
        try:
            while True:
                item = self._queue.get()
                if item[0] == "message" and len(item) == 5:
                    _, topic, data, log_ns, pub_ns = item
                    sequence = self._counts[topic]
                    writer.add_message(channel_id=channel_ids[topic], log_time=log_ns,
                                       data=data, publish_time=pub_ns,
                                       sequence=sequence & 0xFFFFFFFF)
                    with self._stats_lock:
                        self._counts[topic] = sequence + 1
                        self._message_count += 1
                        if self._start_ns is None or log_ns < self._start_ns:
                            self._start_ns = log_ns
                        if self._end_ns is None or log_ns > self._end_ns:
                            self._end_ns = log_ns
                elif item[0] == "topic" and len(item) == 3:
                    _, record, text = item
                    schema_id = schema_ids.get(record.type_name)
                    if schema_id is None:
                        schema_id = writer.register_schema(
                            name=record.type_name, encoding=SCHEMA_ENCODING,
                            data=text.encode("utf-8"))
                        schema_ids[record.type_name] = schema_id
                    channel_ids[record.name] = writer.register_channel(
                        topic=record.name, message_encoding=MESSAGE_ENCODING,
                        schema_id=schema_id,
                        metadata={"offered_qos_profiles":
                                  dump_yaml([dict(q) for q in record.offered_qos_profiles]),
                                  "topic_type_hash": record.type_description_hash})
                    with self._stats_lock:
                        self._topics[record.name] = record
                        self._counts[record.name] = 0
                else:  # "close"
                    break
        except Exception as exc:  # noqa: BLE001 - reported to the caller by close()/write()
            self._error = exc
        metadata = self.metadata()
        try:
            # rosbag2's MCAP plugin stores the same metadata inside the file.
            writer.add_metadata(
                "rosbag2",
                {"serialized_metadata": dump_yaml(metadata["rosbag2_bagfile_information"])})
            writer.finish()
        except Exception as exc:  # noqa: BLE001
            self._error = self._error or exc
        finally:
            stream.close()
        try:
            write_metadata(self._path, metadata)
        except Exception as exc:  # noqa: BLE001
            self._error = self._error or _MetadataNotWritten(self._path, self.mcap_path, exc)

    # ------------------------------------------------------------------ closing
    def request_close(self) -> None:
        """Ask the owner of the writer to close it; safe inside a signal handler.

        Only sets :attr:`close_requested` (no locks, no I/O).
        """
        self._close_requested = True

    def metadata(self) -> dict[str, Any]:
        """Return the bag metadata as rosbag2 writes it to ``metadata.yaml``.

        Returns
        -------
        dict
            ``{"rosbag2_bagfile_information": {...}}`` with the version 9 keys,
            for the messages in the file so far.
        """
        with self._stats_lock:
            topics = [topic_entry(t.name, t.type_name, t.offered_qos_profiles,
                                  t.type_description_hash, self._counts[t.name])
                      for t in self._topics.values()]
            start_ns, end_ns = self._start_ns, self._end_ns
        return bag_information(self._mcap_name, topics, start_ns, end_ns,
                               storage_id=self._storage_id)

    def close(self, timeout: float | None = None) -> None:
        """Write all queued messages, finish the MCAP, write ``metadata.yaml``.

        Idempotent. Call from normal code (not from a signal handler; see
        :meth:`request_close`).

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait for the writer thread (forever when None).

        Raises
        ------
        OSError
            If writing failed (the bag holds what was written before), or
            the writer thread did not finish within ``timeout``.
        """
        with self._api_lock:
            if not self._closing:
                self._closing = True
                self._queue.put(("close",))
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise OSError(f"bag {str(self._path)!r}: writer still busy after {timeout} s")
        self._closed = True
        _OPEN_WRITERS.discard(self)
        if isinstance(self._error, _MetadataNotWritten):
            raise OSError(str(self._error))
        if self._error is not None:
            raise OSError(f"bag {str(self._path)!r}: writing failed: {self._error!r}")

    def __enter__(self) -> "BagWriter":
        """Return the writer itself."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> Literal[False]:
        """Close the bag, also when the block raised."""
        self.close()
        return False


_OPEN_WRITERS: "weakref.WeakSet[BagWriter]" = weakref.WeakSet()


@atexit.register
def _close_open_writers() -> None:
    # The writer threads are daemons, still alive while atexit runs.
    for writer in list(_OPEN_WRITERS):
        with contextlib.suppress(Exception):
            writer.close(timeout=10.0)


@contextlib.contextmanager
def request_close_on_signals(writer: BagWriter,
                             signums: Sequence[int] = (signal.SIGINT, signal.SIGTERM)
                             ) -> Iterator[BagWriter]:
    """Make SIGINT/SIGTERM call ``writer.request_close()`` inside the block.

    For processes without rclpy's own signal handling (rclpy.init installs
    handlers that shut the context down instead; a node then closes the
    writer in its ``finally``). Must be entered from the main thread. The
    previous handlers are restored on exit.

    Parameters
    ----------
    writer : BagWriter
        The writer to flag.
    signums : sequence of int
        Signals to catch.

    Yields
    ------
    BagWriter
        ``writer``.
    """
    previous: dict[int, Any] = {}  # signal.signal's previous handlers

    def handler(signum: int, frame: FrameType | None) -> None:
        writer.request_close()

    try:
        for signum in signums:
            previous[signum] = signal.signal(signum, handler)
        yield writer
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)


__all__ = ["BagWriter", "message_cdr", "TopicRecord", "qos_profile_to_dict",
           "request_close_on_signals", "METADATA_VERSION", "METADATA_FILENAME", "MCAP_PROFILE",
           "MESSAGE_ENCODING", "ROS_DISTRO"]
