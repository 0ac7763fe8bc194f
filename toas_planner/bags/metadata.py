"""rosbag2's ``metadata.yaml`` (version 9): built, written, and rebuilt from an MCAP.

One builder (:func:`bag_information`) serves the bag writer, which fills it
from what it wrote, and :func:`reindex`, which fills it from what an MCAP
file holds. ``reindex`` is what ``toas bag reindex DIR`` runs: a bag whose
``metadata.yaml`` could not be written (directory made read-only or
immutable while recording, disk full at close) has a complete MCAP, and
rosbag2-format readers (rosbags, ``ros2 bag info``) open the directory only
with that file; rosbag2's own ``ros2 bag reindex`` does the same for its
bags. Without rclpy: a review machine can repair a bag.
"""

import os
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

import yaml
from mcap.reader import make_reader

#: rosbag2 metadata version written (Jazzy).
METADATA_VERSION = 9

#: ROS distribution recorded in the metadata.
ROS_DISTRO = "jazzy"

#: Name of the metadata file inside a bag directory.
METADATA_FILENAME = "metadata.yaml"

#: Message encoding of every channel (rosbag2's ``serialization_format``).
MESSAGE_ENCODING = "cdr"

#: The 8 bytes an MCAP file starts and, once closed, ends with.
MCAP_MAGIC = b"\x89MCAP0\r\n"

#: Storage plug-in of the bags this package writes.
STORAGE_ID = "mcap"


def dump_yaml(data: Any) -> str:
    """Return ``data`` as block-style YAML, keys in insertion order."""
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False, width=1 << 16)


def topic_entry(name: str, type_name: str, qos_profiles: Sequence[Mapping[str, Any]],
                type_hash: str, message_count: int) -> Dict[str, Any]:
    """Return one ``topics_with_message_count`` entry.

    Parameters
    ----------
    name : str
        Topic name, e.g. ``/joint_states``.
    type_name : str
        ``pkg/msg/Type``.
    qos_profiles : sequence of dict
        Offered QoS profiles in rosbag2's version-9 form.
    type_hash : str
        ``RIHS01_...`` or empty.
    message_count : int
        Messages on the topic.
    """
    return {"topic_metadata": {
        "name": name,
        "type": type_name,
        "serialization_format": MESSAGE_ENCODING,
        "offered_qos_profiles": [dict(q) for q in qos_profiles],
        "type_description_hash": type_hash,
    }, "message_count": int(message_count)}


def bag_information(mcap_name: str, topics: Iterable[Dict[str, Any]],
                    start_ns: Optional[int], end_ns: Optional[int],
                    storage_id: str = STORAGE_ID,
                    ros_distro: str = ROS_DISTRO) -> Dict[str, Any]:
    """Return ``{"rosbag2_bagfile_information": {...}}`` with the version 9 keys.

    Parameters
    ----------
    mcap_name : str
        File name of the one storage file, relative to the bag directory.
    topics : iterable of dict
        :func:`topic_entry` results, in the bag's topic order.
    start_ns, end_ns : int or None
        Log times of the first and last message (ns); None for an empty bag.
    storage_id : str
    ros_distro : str

    Returns
    -------
    dict
    """
    topics = list(topics)
    start = 0 if start_ns is None else int(start_ns)
    duration = 0 if start_ns is None or end_ns is None else int(end_ns) - int(start_ns)
    count = sum(int(t["message_count"]) for t in topics)
    info = {
        "version": METADATA_VERSION,
        "storage_identifier": storage_id,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": topics,
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [mcap_name],
        "files": [{
            "path": mcap_name,
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": duration},
            "message_count": count,
        }],
        "custom_data": {},
        "ros_distro": ros_distro,
    }
    return {"rosbag2_bagfile_information": info}


def write_metadata(directory: "os.PathLike[str] | str", metadata: Mapping[str, Any]) -> Path:
    """Write ``metadata.yaml`` into ``directory`` atomically; return its path.

    A reader never sees a half-written file: the text goes to a temporary
    file that is renamed over ``metadata.yaml``. Raises ``OSError`` when the
    directory cannot be written (the temporary file is removed if it was
    created).
    """
    path = Path(directory) / METADATA_FILENAME
    tmp = path.with_name(METADATA_FILENAME + ".tmp")
    try:
        tmp.write_text(dump_yaml(dict(metadata)), encoding="utf-8")
        tmp.replace(path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    return path


def _qos_profiles(channel_metadata: Mapping[str, str], topic: str) -> List[Dict[str, Any]]:
    text = channel_metadata.get("offered_qos_profiles", "")
    if not text:
        return []
    try:
        profiles = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"channel {topic!r}: offered_qos_profiles is not YAML: {exc}") \
            from None
    if profiles is None:
        return []
    if not isinstance(profiles, list) or not all(isinstance(p, dict) for p in profiles):
        raise ValueError(f"channel {topic!r}: offered_qos_profiles must be a list of "
                         f"mappings, got {type(profiles).__name__}")
    return profiles


def metadata_from_mcap(mcap_path: "os.PathLike[str] | str") -> Dict[str, Any]:
    """Rebuild a bag's metadata from its MCAP file alone.

    Topics (name, type from the channel's schema, offered QoS and type hash
    from the channel metadata) come in channel-id order, as the writer
    registered them; message counts and the time range come from reading
    every message record (not from the summary statistics, so a wrong
    statistics record does not carry over).

    Parameters
    ----------
    mcap_path : path-like
        A closed MCAP file (with its summary section).

    Returns
    -------
    dict
        ``{"rosbag2_bagfile_information": {...}}`` as :func:`bag_information`.

    Raises
    ------
    ValueError
        If the file is not a ROS 2 MCAP or has no summary (its writer never
        closed it: a reader of the directory would still reject it).
    """
    mcap_path = Path(mcap_path)
    with open(mcap_path, "rb") as stream:
        # A closed MCAP ends with the magic after its footer; a file cut
        # short does not, and its "footer" would be whatever bytes are last.
        stream.seek(0, os.SEEK_END)
        if stream.tell() >= 2 * len(MCAP_MAGIC):
            stream.seek(-len(MCAP_MAGIC), os.SEEK_END)
            closed = stream.read() == MCAP_MAGIC
            stream.seek(0)
            if stream.read(len(MCAP_MAGIC)) == MCAP_MAGIC and not closed:
                raise ValueError(f"{str(mcap_path)!r} has no summary section: its writer "
                                 "never closed it, so no metadata.yaml makes it readable")
        stream.seek(0)
        try:
            reader = make_reader(stream)
            header = reader.get_header()
            summary = reader.get_summary()
        except Exception as exc:  # noqa: BLE001 - any parse failure is a bad file
            raise ValueError(f"{str(mcap_path)!r} is not a readable MCAP file: {exc}") \
                from None
        if header.profile != "ros2":
            raise ValueError(f"{str(mcap_path)!r}: MCAP profile is {header.profile!r}, "
                             "not 'ros2'")
        if summary is None:
            raise ValueError(f"{str(mcap_path)!r} has no summary section: its writer never "
                             "closed it, so no metadata.yaml makes it readable")
        counts = {channel_id: 0 for channel_id in summary.channels}
        start_ns: Optional[int] = None
        end_ns: Optional[int] = None
        for _, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.id] = counts.get(channel.id, 0) + 1
            if start_ns is None or message.log_time < start_ns:
                start_ns = message.log_time
            if end_ns is None or message.log_time > end_ns:
                end_ns = message.log_time
    topics = []
    for channel_id, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        if channel.message_encoding != MESSAGE_ENCODING:
            raise ValueError(f"channel {channel.topic!r}: message encoding "
                             f"{channel.message_encoding!r}, expected {MESSAGE_ENCODING!r}")
        topics.append(topic_entry(
            channel.topic, schema.name if schema is not None else "",
            _qos_profiles(channel.metadata, channel.topic),
            channel.metadata.get("topic_type_hash", ""), counts[channel_id]))
    return bag_information(mcap_path.name, topics, start_ns, end_ns)


def reindex(bag_dir: "os.PathLike[str] | str") -> Dict[str, Any]:
    """Rebuild ``bag_dir/metadata.yaml`` from the bag's one MCAP file.

    Parameters
    ----------
    bag_dir : path-like
        A bag directory holding exactly one ``.mcap`` file.

    Returns
    -------
    dict
        ``bag`` (directory), ``mcap`` (file name), ``replaced`` (an earlier
        metadata.yaml was overwritten), ``topics`` and ``message_count``.

    Raises
    ------
    ValueError
        If the directory or its MCAP is missing or unreadable.
    OSError
        If ``metadata.yaml`` cannot be written (a read-only directory).
    """
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise ValueError(f"bag_dir {str(bag_dir)!r} is not a directory")
    found = sorted(bag_dir.glob("*.mcap"))
    if len(found) != 1:
        raise ValueError(f"bag_dir {str(bag_dir)!r}: expected one .mcap file, found "
                         f"{len(found)}")
    metadata = metadata_from_mcap(found[0])
    replaced = (bag_dir / METADATA_FILENAME).exists()
    write_metadata(bag_dir, metadata)
    info = metadata["rosbag2_bagfile_information"]
    return {"bag": str(bag_dir), "mcap": found[0].name, "replaced": replaced,
            "topics": len(info["topics_with_message_count"]),
            "message_count": info["message_count"]}


__all__ = ["METADATA_VERSION", "ROS_DISTRO", "METADATA_FILENAME", "MESSAGE_ENCODING",
           "STORAGE_ID", "bag_information", "dump_yaml", "metadata_from_mcap", "reindex",
           "topic_entry", "write_metadata"]
