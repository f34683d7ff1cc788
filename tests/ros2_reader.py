"""The other side of tests/test_ros2_dds.py: a second DDS participant, in a process of its
own, that reads withme's ROS-2-named topics as a ROS 2 subscriber's middleware would.

``python ros2_reader.py DOMAIN N OUT.json``: subscribes to the topics of
:data:`withme.ros2.dds.ROS2_TOPICS` by their DDS names and types, and to ``person_1``'s
latched ``face_id`` and ``anonymous`` (ROS 2's latched QoS), prints ``ready``, and
writes what it read (samples, and the names and types of the remote writers from DDS's
discovery data) to OUT.json once it has N samples of each topic and one of each latched
topic (or after 60 s).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path


def main() -> int:
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from withme.io.rosmsg import person_topic
    from withme.ros2.dds import (
        ROS2_TOPICS,
        dds_topic,
        dds_type,
        latched_qos,
        participant,
        ros2_qos,
    )

    domain, n, out = int(sys.argv[1]), int(sys.argv[2]), Path(sys.argv[3])
    dp = participant(domain)
    qos, latched = ros2_qos(), latched_qos()
    readers = {topic: DataReader(dp, Topic(dp, dds_topic(topic), dds_type(kind), qos=qos),
                                 qos=qos) for topic, kind in ROS2_TOPICS.items()}
    once = {person_topic("person_1", "face_id"): "std_msgs/String",
            person_topic("person_1", "anonymous"): "std_msgs/Bool"}
    readers.update({topic: DataReader(dp, Topic(dp, dds_topic(topic), dds_type(kind),
                                                qos=latched), qos=latched)
                    for topic, kind in once.items()})
    discovery = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    print("ready", flush=True)
    got: dict[str, list] = {topic: [] for topic in readers}
    writers: set[tuple[str, str]] = set()
    end = time.monotonic() + 60
    while time.monotonic() < end and any(len(v) < (1 if t in once else n)
                                         for t, v in got.items()):
        for topic, reader in readers.items():
            got[topic] += [_plain(dataclasses.asdict(s)) for s in reader.take(100)]
        writers |= {(p.topic_name, p.type_name) for p in discovery.take(100)}
        time.sleep(0.02)
    writers |= {(p.topic_name, p.type_name) for p in discovery.take(100)}
    out.write_text(json.dumps({"samples": got, "writers": sorted(writers)}))
    return 0


def _plain(v: object) -> object:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_plain(x) for x in v]
    if isinstance(v, float) and math.isnan(v):
        return None
    return v


if __name__ == "__main__":
    sys.exit(main())
