"""Reads an mcaa bag with two outside readers and prints what they saw, as one JSON object.

- rosbags (AnyReader): opens the rosbag2 directory by its metadata.yaml, registers the types
  from the bag's own ros2msg schemas, and deserialises every message of every topic;
- mcap + mcap-ros2-support: reads the .mcap file and decodes every message with the ROS 2
  decoder factory, from the same schemas.

Usage: python read_bag.py BAG_DIR
"""

import json
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML


def main() -> None:
    bag = Path(sys.argv[1])
    meta = YAML(typ="safe").load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out = {
        "metadata": {
            "message_count": meta["message_count"],
            "topics": {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]},
            "types": {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in meta["topics_with_message_count"]},
            "custom": meta.get("custom_data") or {},
        }
    }

    # rosbags: the bag's schemas only (an empty store: nothing comes from rosbags' own types).
    counts: dict[str, int] = {}
    fitness: dict[int, float] = {}
    steps: dict[int, int] = {}
    store = get_typestore(Stores.EMPTY)
    with AnyReader([bag], default_typestore=store) as reader:
        for conn, _t, raw in reader.messages(connections=reader.connections):
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/env/state":
                fitness[int(msg.episode)] = float(msg.team_fitness)
                steps[int(msg.episode)] = int(msg.step)
                assert len(msg.agents) > 0 and len(msg.pois) > 0
            elif conn.topic.endswith("/observation"):
                assert msg.agent_id and len(msg.data) > 0
            elif conn.topic.endswith("/action"):
                assert len(msg.data) == 3
            elif conn.topic == "/env/markers":
                assert msg.markers[0].header.frame_id == "world"
    out["rosbags"] = {"topics": counts, "final_fitness": fitness, "final_step": steps}

    # mcap + mcap-ros2-support.
    counts = {}
    decoded = 0
    file = next(bag.glob("*.mcap"))
    with file.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        out["mcap_profile"] = reader.get_header().profile
        out["mcap_chunks"] = len(summary.chunk_indexes)
        out["mcap_statistics"] = summary.statistics.message_count
        encodings = set()
        for schema, channel, message, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            encodings.add((schema.encoding, channel.message_encoding))
            assert "offered_qos_profiles" in channel.metadata
            decoded += 1
        out["mcap_encodings"] = sorted(list(e) for e in encodings)
    out["mcap"] = {"topics": counts, "decoded": decoded}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
