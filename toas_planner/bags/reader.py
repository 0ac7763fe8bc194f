"""Read the project's rosbag2/MCAP bags for offline review, without rclpy.

Messages are decoded with ``mcap-ros2-support`` from the ``ros2msg`` schemas
stored in the bag itself, so a review machine needs neither ROS nor the
message packages. Decoded messages are plain objects with the fields as
attributes (``msg.header.stamp.sec``, ``msg.position`` as a list).
"""

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from toas_planner.bags.metadata import METADATA_FILENAME


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag.

    Attributes
    ----------
    name : str
        Topic name.
    type_name : str
        ``pkg/msg/Type``.
    message_count : int
        Messages on the topic, from the MCAP summary statistics.
    offered_qos_profiles : str
        The channel's ``offered_qos_profiles`` metadata (YAML text).
    """

    name: str
    type_name: str
    message_count: int
    offered_qos_profiles: str


@dataclass(frozen=True)
class BagMessage:
    """One decoded message.

    Attributes
    ----------
    topic : str
        Topic name.
    type_name : str
        ``pkg/msg/Type``.
    log_time_ns : int
        Receive/record time (ns), the bag's time axis.
    publish_time_ns : int
        Publish time (ns).
    message : object
        The decoded message (attribute access to its fields).
    """

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    # A decoded message is an instance of a class built at run time from its schema.
    message: Any


def _mcap_path(bag: str | os.PathLike[str]) -> Path:
    bag = Path(bag)
    if bag.is_file():
        return bag
    meta_path = bag / METADATA_FILENAME
    if meta_path.is_file():
        info = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
        files = info["rosbag2_bagfile_information"]["relative_file_paths"]
        if len(files) != 1:
            raise ValueError(f"bag {str(bag)!r}: expected one storage file, found {files}")
        return bag / Path(files[0]).name
    found = sorted(bag.glob("*.mcap"))
    if len(found) != 1:
        raise ValueError(f"bag {str(bag)!r}: no metadata.yaml and {len(found)} .mcap files")
    return found[0]


class BagReader:
    """Read a bag directory (or a single ``.mcap`` file).

    Parameters
    ----------
    bag : str or os.PathLike
        A bag directory with ``metadata.yaml`` and one ``.mcap``, or an
        ``.mcap`` file.

    Raises
    ------
    ValueError
        If the bag cannot be located or the MCAP has no summary (it was not
        closed).
    """

    def __init__(self, bag: str | os.PathLike[str]) -> None:
        self._mcap_path = _mcap_path(bag)
        if not self._mcap_path.is_file():
            raise ValueError(f"bag {str(bag)!r}: storage file {str(self._mcap_path)!r} missing")
        meta_path = Path(bag) / METADATA_FILENAME
        self._metadata = (yaml.safe_load(meta_path.read_text(encoding="utf-8"))
                          if Path(bag).is_dir() and meta_path.is_file() else None)
        with open(self._mcap_path, "rb") as stream:
            reader = make_reader(stream)
            self._profile = reader.get_header().profile
            summary = reader.get_summary()
        if summary is None:
            raise ValueError(f"{str(self._mcap_path)!r} has no summary section (not closed)")
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        topics = []
        for channel_id, channel in sorted(summary.channels.items()):
            schema = summary.schemas.get(channel.schema_id)
            topics.append(BagTopic(
                name=channel.topic,
                type_name=schema.name if schema is not None else "",
                message_count=int(counts.get(channel_id, 0)),
                offered_qos_profiles=channel.metadata.get("offered_qos_profiles", "")))
        self._topics = tuple(topics)

    @property
    def mcap_path(self) -> Path:
        """pathlib.Path: the MCAP file read."""
        return self._mcap_path

    @property
    def profile(self) -> str:
        """str: the MCAP profile (``ros2`` for ROS 2 bags)."""
        return self._profile

    @property
    def metadata(self) -> dict[str, Any] | None:
        """Parsed ``metadata.yaml`` as a dict (None for a bare .mcap)."""
        return self._metadata

    @property
    def topics(self) -> tuple[BagTopic, ...]:
        """Topics of the bag (tuple of BagTopic), in channel order."""
        return self._topics

    def message_counts(self) -> dict[str, int]:
        """Return the number of messages per topic.

        Returns
        -------
        dict
            Topic name -> count.
        """
        return {t.name: t.message_count for t in self._topics}

    def messages(self, topics: str | Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Iterate over decoded messages in log-time order.

        Parameters
        ----------
        topics : str or iterable of str, optional
            Only these topics (all when None).

        Yields
        ------
        BagMessage
            One per message.
        """
        if isinstance(topics, str):
            topics = [topics]
        with open(self._mcap_path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    topics=topics, log_time_order=True):
                yield BagMessage(topic=channel.topic,
                                 type_name=schema.name if schema is not None else "",
                                 log_time_ns=int(message.log_time),
                                 publish_time_ns=int(message.publish_time),
                                 message=decoded)


__all__ = ["BagReader", "BagTopic", "BagMessage"]
