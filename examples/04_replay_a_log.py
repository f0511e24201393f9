"""Replay a log: what a recording holds, read back with the official mcap reader, and the tool's path.

    python examples/04_replay_a_log.py recordings/sample_teach.mcap

The recorder writes one MCAP channel per key (JSON messages with their JSON Schema), the Foxglove views
on ``/foxglove/...`` and the UR5's model (docs/recording.md, docs/live-view.md). ``tplfd replay FILE``
publishes a log back onto the bus with its timing.
"""

import argparse
import collections
import json

from mcap.reader import make_reader


def main(argv=None) -> dict[str, int]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", help="an MCAP file written by tplfd's recorder")
    args = parser.parse_args(argv)

    counts: collections.Counter = collections.Counter()
    tool = []
    with open(args.recording, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            counts[channel.topic] += 1
            if schema is not None and schema.name == "tplfd.RobotState/1":
                tool.append(json.loads(message.data)["tool_position"])
    for topic, n in sorted(counts.items()):
        print(f"{n:7d}  {topic}")
    if tool:
        print(f"robot states: {len(tool)}, the tool from {tool[0]} to {tool[-1]}")
    return dict(counts)


if __name__ == "__main__":
    main()
