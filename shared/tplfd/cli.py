"""The ``tplfd`` command line: one noun-verb command per module in ``tplfd.commands``.

    tplfd --help                  list the commands
    tplfd COMMAND --help          the options of one command

Each command module defines ``add_arguments(parser)`` and ``run(args) -> int``; it is imported
only when its command runs, so that ``tplfd echo`` does not pay for torch or OpenCV.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from tplfd.errors import TplfdError

COMMANDS: dict[str, tuple[str, str]] = {
    "sim": ("tplfd.commands.sim", "render a simulated task: demonstrations and new scenes"),
    "teach": ("tplfd.commands.teach", "train a model from a folder of demonstrations"),
    "calibrate": ("tplfd.commands.calibrate", "calibrate the camera from ChArUco board images: camera.json"),
    "config": ("tplfd.commands.config", "print the teach configuration in effect as TOML"),
    "reproduce": ("tplfd.commands.reproduce", "reproduce a path for a new scene image"),
    "evaluate": ("tplfd.commands.evaluate", "accuracy on simulated tasks: teach, reproduce, compare"),
    "plan": ("tplfd.commands.plan", "turn a path into a jerk-limited UR5 trajectory"),
    "bench": ("tplfd.commands.bench", "print benchmark figures (learn, vision, motion, bus)"),
    "router": ("tplfd.commands.router", "run the Zenoh router of the embedded default"),
    "launch": ("tplfd.commands.launch", "start the router, all services and the recorder"),
    "demo": ("tplfd.commands.demo", "the end-to-end demo over the bus on the simulated UR5"),
    "view": ("tplfd.commands.view", "watch the cell live in Foxglove (WebSocket server fed from the bus)"),
    "record": ("tplfd.commands.record", "record bus traffic to an MCAP file"),
    "replay": ("tplfd.commands.replay", "publish an MCAP log back onto the bus"),
    "echo": ("tplfd.commands.echo", "print the messages on a key expression"),
    "list": ("tplfd.commands.list", "list the live services and the keys being published"),
    "hz": ("tplfd.commands.hz", "measure the publishing rate on a key expression"),
    "stop": ("tplfd.commands.stop", "stop the robot (robot/stop: the operator's stop)"),
}


def _usage() -> str:
    width = max(len(name) for name in COMMANDS)
    lines = ["usage: tplfd COMMAND [options]", "", "commands:"]
    lines += [f"  {name:<{width}}  {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "tplfd COMMAND --help shows the options of a command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the process exit code (0 ok, 1 failure, 2 bad usage or input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"tplfd: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module_name, help_ = COMMANDS[name]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"tplfd {name}", description=module.__doc__ or help_,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return int(module.run(args) or 0)
    except TplfdError as error:
        print(f"tplfd {name}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:    # a file that could not be read or written: its name is in the error
        print(f"tplfd {name}: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
